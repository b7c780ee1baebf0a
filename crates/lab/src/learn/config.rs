//! The configuration of a `learn` run: its options, the checked
//! configuration and the manifest (docs/learning.md).

use std::path::PathBuf;

use grasper::SceneParams;
use pnp::{ControllerParams, Variant};
use serde::{Deserialize, Serialize};

use super::sequence::{Sequence, SequenceTrial};
use crate::experiment::{ExperimentConfig, NetworkFile};
use crate::trial::{TrialSpec, TRIAL_S};
use crate::LabError;
use report::BuildInfo;

/// The journal of finished trials while a run is in progress.
pub const JOURNAL: &str = "curve.journal.csv";
/// One row per trial, written at the end.
pub const CURVE: &str = "curve.csv";
/// The network after the last trial.
pub const LEARNED: &str = "learned.toml";
/// The manifest: configuration, program version.
pub const MANIFEST: &str = "manifest.json";

/// What `snsgrasp learn` was given (each `None` takes the default).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LearnOptions {
    /// `--controller`: position, velocity, modulated or plastic.
    pub controller: String,
    /// `--network FILE`: runs this network in place of the built one.
    pub network: Option<PathBuf>,
    /// `--config`: an experiment config file; its `[params]`, `[scene]`,
    /// `noise`, `light_kg` and `heavy_kg` are used.
    pub config: Option<PathBuf>,
    /// `--set NAME=VALUE` (controller parameters).
    pub set: Vec<String>,
    /// `--scene-set NAME=VALUE` (scene parameters).
    pub scene_set: Vec<String>,
    /// `--sequence SPEC`.
    pub sequence: String,
    /// `--trials N`.
    pub trials: Option<usize>,
    /// `--seed S` [default: 1].
    pub seed: Option<u64>,
}

/// Everything that defines a `learn` run (and so its results).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LearnConfig {
    pub controller: Variant,
    pub params: ControllerParams,
    pub scene: SceneParams,
    /// Std of the Gaussian noise on the sensed gripper position (m).
    pub noise_m: f64,
    /// The sequence SPEC as given.
    pub sequence: String,
    pub trials: usize,
    /// Seed of the masses and of the per-trial sensor-noise seeds.
    pub seed: u64,
    /// Mass range of light boxes, [low, high] (kg).
    pub light_kg: [f64; 2],
    /// Mass range of heavy boxes, [low, high] (kg).
    pub heavy_kg: [f64; 2],
    /// A network file that replaces the built network.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub network: Option<NetworkFile>,
}

impl LearnConfig {
    /// Reads and checks the options: the sequence and its trial count
    /// first (nothing else is read for a bad one), then the controller,
    /// its parameters, the scene and the network file.
    pub fn from_options(o: &LearnOptions) -> Result<LearnConfig, LabError> {
        let sequence = Sequence::parse(&o.sequence)?;
        let trials = sequence.resolve_trials(o.trials)?;
        let variant: Variant = o.controller.parse()?;
        let base =
            crate::experiment::configure_trial(variant, o.config.as_deref(), &o.set, &o.scene_set)?;
        let ranges = match &o.config {
            Some(p) => ExperimentConfig::from_toml_file(p)?,
            None => ExperimentConfig::default(),
        };
        let network = match &o.network {
            Some(p) => Some(NetworkFile::from_arg(&format!(
                "{variant}={}",
                p.display()
            ))?),
            None => None,
        };
        let cfg = LearnConfig {
            controller: variant,
            params: base.params,
            scene: base.scene,
            noise_m: base.noise_m,
            sequence: o.sequence.clone(),
            trials,
            seed: o.seed.unwrap_or(1),
            light_kg: ranges.light_kg,
            heavy_kg: ranges.heavy_kg,
            network,
        };
        cfg.validate()?;
        Ok(cfg)
    }

    /// Refuses a configuration that cannot run (a bad sequence, mass
    /// ranges, parameters, a network that does not compile), naming it.
    pub fn validate(&self) -> Result<(), LabError> {
        let seq = Sequence::parse(&self.sequence)?;
        seq.resolve_trials(Some(self.trials))?;
        for (field, r) in [("light_kg", self.light_kg), ("heavy_kg", self.heavy_kg)] {
            if !(r[0].is_finite() && r[1].is_finite() && 0.0 < r[0] && r[0] <= r[1]) {
                return Err(LabError::Config {
                    field: field.into(),
                    value: format!("{r:?}"),
                    rule: "must be [low, high] with 0 < low <= high (kg)".into(),
                });
            }
        }
        let mut probe = self.trial_spec(&self.plan()[0]);
        probe.network = None;
        probe.validate()?;
        let dt = self.scene.dt_s;
        sns::compile(&self.initial_network(), dt)
            .map_err(|e| LabError::Pnp(pnp::PnpError::Network(e)))?;
        Ok(())
    }

    /// The trials of the sequence, in order.
    pub fn plan(&self) -> Vec<SequenceTrial> {
        match Sequence::parse(&self.sequence) {
            Ok(s) => s.plan(self.trials, self.seed, self.light_kg, self.heavy_kg),
            Err(_) => Vec::new(),
        }
    }

    /// The network of the first trial: the file, or the built controller.
    pub fn initial_network(&self) -> sns::NetworkSpec {
        match &self.network {
            Some(n) => n.spec.clone(),
            None => pnp::build(self.controller, &self.params),
        }
    }

    /// The trial spec of sequence trial `t` (stops at success, like the experiment).
    pub fn trial_spec(&self, t: &SequenceTrial) -> TrialSpec {
        TrialSpec {
            variant: self.controller,
            params: self.params.clone(),
            scene: self.scene.clone(),
            mass_kg: t.mass_kg,
            seed: t.seed,
            noise_m: self.noise_m,
            max_time_s: TRIAL_S,
            after_success_s: 0.0,
            network: None,
        }
    }
}

/// `manifest.json` of a `learn` folder.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LearnManifest {
    pub program: String,
    pub command: String,
    pub version: String,
    pub build: BuildInfo,
    pub config: LearnConfig,
    /// The learned parameters, in the order of `curve.csv`'s last columns.
    pub learned: Vec<String>,
}

impl LearnManifest {
    /// The manifest of `cfg` as run by this program.
    pub fn of(cfg: &LearnConfig) -> LearnManifest {
        LearnManifest {
            program: "snsgrasp".into(),
            command: "learn".into(),
            version: env!("CARGO_PKG_VERSION").into(),
            build: BuildInfo::current(&pnp::defaults()),
            config: cfg.clone(),
            learned: pnp::learned_names(&cfg.initial_network()),
        }
    }
}
