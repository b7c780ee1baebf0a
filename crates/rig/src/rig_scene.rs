//! The two scenes a rig stands for, `sim` and `hardware`: named starting
//! points ([`scene::SceneBase`]) that give a full [`SceneParams`], with
//! the rig's models among them (the gantry servo's feed and acceleration,
//! the closure muscle's lag, the pressure sensors' gain, offset, noise and
//! counts). `sim` is the lab's simulated grasper; `hardware` models the
//! weaker physical grasper of the paper's hardware trials (its parameters
//! and where they come from are on [`scene::SceneBase::Hardware`] and in
//! `docs/rig.md`). Any settable value is then changed by name
//! ([`RigScene::with_set`], `--scene-set`, `--scene-config`). The host uses
//! a scene's grasp and release points and pad pressure; a virtual rig
//! also serves it.
//!
//! Plain data (no physics engine): the physics is grasper's `Env`, the
//! serving loop the `virtual_rig` module (feature `virtual`).

use std::collections::BTreeMap;

use scene::{SceneBase, SceneConfig, SceneParams};
use serde::{Deserialize, Serialize};

use crate::error::RigError;

pub use scene::{HARDWARE_JAW_FRICTION, HARDWARE_PAD_PSI};

/// Which grasper a rig stands for: the base of the scene the host's grasp
/// points and pad pressure come from, and of the scene a virtual rig
/// simulates ([`scene::SceneBase`] has the values).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RigScene {
    /// The lab's simulated grasper ([`scene::SceneBase::Sim`]).
    Sim,
    /// The physical grasper of the paper's hardware rows
    /// ([`scene::SceneBase::Hardware`]).
    Hardware,
}

impl RigScene {
    /// Parses `sim` or `hardware`.
    pub fn parse(s: &str) -> Result<RigScene, RigError> {
        match s {
            "sim" => Ok(RigScene::Sim),
            "hardware" => Ok(RigScene::Hardware),
            _ => Err(RigError::param("--scene", s, "must be sim or hardware")),
        }
    }

    /// The scene base of this rig scene.
    pub fn base(self) -> SceneBase {
        match self {
            RigScene::Sim => SceneBase::Sim,
            RigScene::Hardware => SceneBase::Hardware,
        }
    }

    /// The rig scene of a scene base.
    pub fn of_base(base: SceneBase) -> RigScene {
        match base {
            SceneBase::Sim => RigScene::Sim,
            SceneBase::Hardware => RigScene::Hardware,
        }
    }

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        self.base().name()
    }

    /// The default object mass (g): the sim's 500 g box, the paper's 173.4 g prism.
    pub fn default_mass_g(self) -> f64 {
        self.base().default_mass_g()
    }

    /// The scene parameters with an object of `mass_g`, validated
    /// (`SceneParams::validate`).
    pub fn scene_params(self, mass_g: f64) -> Result<SceneParams, RigError> {
        self.with_set(&BTreeMap::new(), mass_g)
    }

    /// The scene with the settable values `set` changed (by name, in name
    /// order, each checked as `--scene-set` checks it) and an object of
    /// `mass_g`, validated.
    pub fn with_set(
        self,
        set: &BTreeMap<String, f64>,
        mass_g: f64,
    ) -> Result<SceneParams, RigError> {
        if !(mass_g.is_finite() && mass_g > 0.0) {
            return Err(RigError::param("--mass-g", mass_g, "must be > 0 g"));
        }
        let cfg = SceneConfig {
            base: Some(self.base()),
            set: set.clone(),
        };
        Ok(cfg.params_with_mass(self.base(), mass_g)?)
    }

    /// The pad pressure the scene's soft jaws are set to (psi); hosts command it.
    pub fn pad_psi(self) -> f64 {
        self.base().params().pressure_psi
    }
}

/// A reading quantised to the sensor's counts of `quantum_psi` (psi).
pub fn quantise(psi: f64, quantum_psi: f64) -> f64 {
    (psi / quantum_psi).round() * quantum_psi
}

/// The rig's scene from the command line: a base (`--scene`, else the
/// file's `base`, else `default`), a scene config file (`--scene-config`)
/// and `--scene-set NAME=VALUE` items applied after it. A `--scene` that
/// contradicts the file's `base` is refused, naming both.
pub fn scene_from_args(
    scene: Option<&str>,
    config: Option<&std::path::Path>,
    sets: &[String],
    default: RigScene,
) -> Result<(RigScene, BTreeMap<String, f64>), RigError> {
    let given = scene.map(RigScene::parse).transpose()?;
    let mut cfg = match config {
        Some(p) => SceneConfig::read(p)?,
        None => SceneConfig {
            base: None,
            set: BTreeMap::new(),
        },
    };
    if let (Some(g), Some(b), Some(p)) = (given, cfg.base, config) {
        if g.base() != b {
            return Err(RigError::param(
                "--scene",
                g.name(),
                &format!("contradicts base = {:?} of {}", b.name(), p.display()),
            ));
        }
    }
    let scene = given.or(cfg.base.map(RigScene::of_base)).unwrap_or(default);
    for s in sets {
        let (name, value) = s
            .split_once('=')
            .ok_or_else(|| RigError::param("--scene-set", s, "must be NAME=VALUE"))?;
        let (name, value) = (name.trim(), value.trim());
        let v: f64 = value.parse().map_err(|_| {
            RigError::param(&format!("--scene-set {name}"), value, "is not a number")
        })?;
        cfg.set(name, v, scene.base())?;
    }
    Ok((scene, cfg.set))
}
