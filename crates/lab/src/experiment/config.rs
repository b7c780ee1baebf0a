//! The configuration of a Fig. 5 / Table 1 experiment: the protocol
//! (controllers, repetitions, objects per group, mass ranges, seed, sensor
//! noise), the controller parameters, parameter sweeps and the shard, with
//! parsing (TOML file, `NAME=V1,V2`, `I/N`) and validation.
//!
//! This is plain data; it does not plan or run trials (see the parent module).

use std::collections::BTreeMap;
use std::path::Path;
use std::str::FromStr;

use grasper::SceneParams;
use pnp::{ControllerParams, Variant};
use serde::{Deserialize, Serialize};

use crate::LabError;

/// Groups of the protocol: heavy fraction P_h = 0, 0.1, ..., 1.0.
pub const GROUPS: u32 = 11;

/// Most repetitions of a protocol.
pub const MAX_REPS: u32 = 1000;
/// Most objects per group.
pub const MAX_OBJECTS: u32 = 10_000;

/// The fraction of heavy objects of group `g` (0..[`GROUPS`]): `g / 10`.
pub fn heavy_fraction(group: u32) -> f64 {
    f64::from(group) / f64::from(GROUPS - 1)
}

/// One swept parameter and its values, in the order given: a controller
/// parameter (`--set`, `[params]`) or a scene parameter (`--scene-set`,
/// `[scene]`; see [`SceneParams::is_named`]; the two tables share no name).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sweep {
    pub name: String,
    pub values: Vec<f64>,
}

impl FromStr for Sweep {
    type Err = LabError;
    /// Parses `NAME=V1,V2,...` (whitespace around items is ignored).
    fn from_str(s: &str) -> Result<Sweep, LabError> {
        let (name, values) = s.split_once('=').ok_or_else(|| LabError::Config {
            field: "--set".into(),
            value: s.into(),
            rule: "must be NAME=VALUE or NAME=V1,V2,...".into(),
        })?;
        let name = name.trim().to_string();
        let values = values
            .split(',')
            .map(|v| {
                v.trim().parse::<f64>().map_err(|_| LabError::Config {
                    field: format!("--set {name}"),
                    value: v.trim().into(),
                    rule: "is not a number".into(),
                })
            })
            .collect::<Result<Vec<f64>, LabError>>()?;
        Ok(Sweep { name, values })
    }
}

impl Sweep {
    /// Whether this sweeps a scene parameter (else a controller parameter).
    pub fn is_scene(&self) -> bool {
        SceneParams::is_named(&self.name)
    }
}

/// Parses `NAME=V1,V2,...` given to `flag` (`--set` for a controller
/// parameter, `--scene-set` for a scene parameter): an unknown name is
/// refused before the values are read, then each value must be a number.
pub fn parse_sweep(s: &str, flag: &str) -> Result<Sweep, LabError> {
    if let Some((name, _)) = s.split_once('=') {
        crate::params::check_name(name.trim(), flag == "--scene-set", flag)?;
    }
    s.parse::<Sweep>().map_err(|e| match e {
        LabError::Config { field, value, rule } => LabError::Config {
            field: field.replace("--set", flag),
            value,
            rule,
        },
        other => other,
    })
}

/// A deterministic part `index` of `count` (1-based) of an experiment's trials:
/// the trials whose canonical index `i` has `i % count == index - 1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub index: u32,
    pub count: u32,
}

impl Shard {
    /// The shard `index` of `count`; refuses a zero count or an index
    /// outside 1..=count, naming the value.
    pub fn new(index: u32, count: u32) -> Result<Shard, LabError> {
        let shard = Shard { index, count };
        shard.check()?;
        Ok(shard)
    }

    /// Whether the trial with canonical index `i` belongs to this shard. An
    /// invalid shard (refused by [`Shard::new`] and by validation) holds none.
    pub fn holds(&self, i: usize) -> bool {
        self.count != 0 && i % self.count as usize == self.index.wrapping_sub(1) as usize
    }

    /// Refuses a zero count or an index outside 1..=count.
    pub fn check(&self) -> Result<(), LabError> {
        if self.count == 0 || self.index == 0 || self.index > self.count {
            return Err(LabError::Config {
                field: "shard".into(),
                value: self.to_string(),
                rule: "must be I/N with 1 <= I <= N".into(),
            });
        }
        Ok(())
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl FromStr for Shard {
    type Err = LabError;
    /// Parses `I/N` with 1 <= I <= N.
    fn from_str(s: &str) -> Result<Shard, LabError> {
        let bad = || LabError::Config {
            field: "shard".into(),
            value: s.into(),
            rule: "must be I/N with 1 <= I <= N".into(),
        };
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let shard = Shard {
            index: i.trim().parse().map_err(|_| bad())?,
            count: n.trim().parse().map_err(|_| bad())?,
        };
        shard.check()?;
        Ok(shard)
    }
}

/// Everything that defines an experiment (and so its results). The number
/// of threads is not part of it: results do not depend on it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentConfig {
    /// Controllers, in the order of the output rows and plot lines.
    pub controllers: Vec<Variant>,
    /// Repetitions; masses are drawn afresh for each.
    pub reps: u32,
    /// Objects (boxes) per group.
    pub objects: u32,
    /// Seed of the masses and of the per-trial sensor-noise seeds.
    pub seed: u64,
    /// Std of the Gaussian noise on the sensed gripper position (m).
    pub noise_m: f64,
    /// Mass range of heavy boxes, [low, high] (kg).
    pub heavy_kg: [f64; 2],
    /// Mass range of light boxes, [low, high] (kg).
    pub light_kg: [f64; 2],
    /// Controller parameters (before sweeps).
    pub params: ControllerParams,
    /// The scene (box mass and sensor noise are set per trial).
    #[serde(default)]
    pub scene: SceneParams,
    /// Swept parameters; the protocol runs for each point of their cartesian
    /// product (first sweep outermost).
    pub sweeps: Vec<Sweep>,
    /// Run only this part of the trials; `None` runs them all.
    pub shard: Option<Shard>,
    /// Network files that replace the built network of a controller
    /// (`--network VARIANT=FILE`); sweeps then do not change that network.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub networks: Vec<NetworkFile>,
}

/// A network file standing in for the built network of one controller.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NetworkFile {
    pub variant: Variant,
    /// Where it was read from (for the reader; the spec is what counts).
    pub path: String,
    pub spec: sns::NetworkSpec,
}

impl NetworkFile {
    /// Parses `VARIANT=FILE`, loads the file and checks that it has every
    /// input and neuron the controller needs and compiles at the scene's dt.
    pub fn from_arg(arg: &str) -> Result<Self, LabError> {
        let bad = |rule: &str| LabError::Config {
            field: "--network".into(),
            value: arg.into(),
            rule: rule.into(),
        };
        let (v, path) = arg
            .split_once('=')
            .ok_or_else(|| bad("must be VARIANT=FILE"))?;
        let variant: Variant = v.parse().map_err(LabError::Pnp)?;
        let spec = sns::NetworkSpec::load(Path::new(path))?;
        let file = NetworkFile {
            variant,
            path: path.to_string(),
            spec,
        };
        file.check(grasper::SceneParams::default().dt_s)?;
        Ok(file)
    }

    /// Refuses a network the controller cannot run, naming the file.
    pub fn check(&self, dt: f64) -> Result<(), LabError> {
        let named = |message: String| LabError::NetworkInvalid {
            path: self.path.clone().into(),
            message,
        };
        pnp::check_network(&self.spec).map_err(|e| named(e.to_string()))?;
        sns::compile(&self.spec, dt).map_err(|e| named(e.to_string()))?;
        Ok(())
    }
}

impl Default for ExperimentConfig {
    /// The paper's protocol: 3 controllers x 3 repetitions x 11 groups x 20
    /// objects, heavy 0.5-1.0 kg, light 0.05-0.3 kg, no sensor noise, seed 1.
    fn default() -> Self {
        ExperimentConfig {
            controllers: Variant::ALL.to_vec(),
            reps: 3,
            objects: 20,
            seed: 1,
            noise_m: 0.0,
            heavy_kg: [0.5, 1.0],
            light_kg: [0.05, 0.3],
            params: ControllerParams::default(),
            scene: SceneParams::default(),
            sweeps: Vec::new(),
            shard: None,
            networks: Vec::new(),
        }
    }
}

/// The `--config` file: protocol fields and a `[params]` table, all optional.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct ConfigFile {
    controllers: Option<Vec<String>>,
    reps: Option<u32>,
    objects: Option<u32>,
    seed: Option<u64>,
    noise: Option<f64>,
    heavy_kg: Option<[f64; 2]>,
    light_kg: Option<[f64; 2]>,
    /// The scene's starting point, `sim` (the default) or `hardware`, as
    /// in a scene config file (`scene::SceneConfig`).
    base: Option<String>,
    params: Option<BTreeMap<String, OneOrMany>>,
    scene: Option<BTreeMap<String, OneOrMany>>,
}

/// A `[params]` or `[scene]` entry: one value, or a list of values to sweep.
#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum OneOrMany {
    One(f64),
    Many(Vec<f64>),
}

impl ExperimentConfig {
    /// The network file that replaces `variant`'s built network, if any.
    pub fn network_of(&self, variant: Variant) -> Option<std::sync::Arc<sns::NetworkSpec>> {
        self.networks
            .iter()
            .find(|n| n.variant == variant)
            .map(|n| std::sync::Arc::new(n.spec.clone()))
    }

    /// Reads a TOML config file (fields `controllers`, `reps`, `objects`,
    /// `seed`, `noise`, `heavy_kg`, `light_kg`, the scene's `base`, a
    /// `[params]` and a `[scene]` table) over the defaults; a scene config
    /// file (`base` and `[scene]`, docs/scene.md) is one. Does not validate the result; call [`Self::validate`].
    pub fn from_toml_file(path: &Path) -> Result<ExperimentConfig, LabError> {
        let text = std::fs::read_to_string(path).map_err(|source| LabError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str(&text).map_err(|e| LabError::ConfigFile {
            path: path.to_path_buf(),
            message: match e {
                LabError::ConfigFile { message, .. } => message,
                other => other.to_string(),
            },
        })
    }

    /// Parses TOML config text (see [`Self::from_toml_file`]).
    pub fn from_toml_str(text: &str) -> Result<ExperimentConfig, LabError> {
        let file: ConfigFile = toml::from_str(text).map_err(|e| LabError::ConfigFile {
            path: "<config>".into(),
            message: e.to_string(),
        })?;
        let mut cfg = ExperimentConfig::default();
        if let Some(c) = file.controllers {
            cfg.controllers = parse_controllers(&c)?;
        }
        cfg.reps = file.reps.unwrap_or(cfg.reps);
        cfg.objects = file.objects.unwrap_or(cfg.objects);
        cfg.seed = file.seed.unwrap_or(cfg.seed);
        cfg.noise_m = file.noise.unwrap_or(cfg.noise_m);
        cfg.heavy_kg = file.heavy_kg.unwrap_or(cfg.heavy_kg);
        cfg.light_kg = file.light_kg.unwrap_or(cfg.light_kg);
        if let Some(b) = file.base {
            let base = grasper::SceneBase::parse(&b).ok_or_else(|| LabError::Config {
                field: "base".into(),
                value: b.clone(),
                rule: "must be sim or hardware".into(),
            })?;
            cfg.scene = base.params();
        }
        for (name, value) in file.params.unwrap_or_default() {
            crate::params::check_name(&name, false, "[params]")?;
            match value {
                OneOrMany::One(v) => set_param(&mut cfg.params, &name, v)?,
                OneOrMany::Many(values) => cfg.sweeps.push(Sweep { name, values }),
            }
        }
        for (name, value) in file.scene.unwrap_or_default() {
            crate::params::check_name(&name, true, "[scene]")?;
            match value {
                OneOrMany::One(v) => crate::params::set_scene(&mut cfg.scene, &name, v)?,
                OneOrMany::Many(values) => cfg.sweeps.push(Sweep { name, values }),
            }
        }
        Ok(cfg)
    }

    /// Checks every field; the error names the field, the value and the rule.
    pub fn validate(&self) -> Result<(), LabError> {
        let bad = |field: &str, value: String, rule: &str| {
            Err(LabError::Config {
                field: field.into(),
                value,
                rule: rule.into(),
            })
        };
        if self.controllers.is_empty() {
            return bad("controllers", "[]".into(), "must name at least one");
        }
        for (i, c) in self.controllers.iter().enumerate() {
            if self.controllers[..i].contains(c) {
                return bad("controllers", c.to_string(), "is listed twice");
            }
        }
        if self.reps == 0 {
            return bad("reps", "0".into(), "must be at least 1");
        }
        if self.objects == 0 {
            return bad("objects", "0".into(), "must be at least 1");
        }
        if self.reps > MAX_REPS {
            return bad("reps", self.reps.to_string(), "must be at most 1000");
        }
        if self.objects > MAX_OBJECTS {
            return bad("objects", self.objects.to_string(), "must be at most 10000");
        }
        if !(self.noise_m.is_finite() && self.noise_m >= 0.0) {
            return bad("noise", self.noise_m.to_string(), "must be >= 0 m");
        }
        for (field, [lo, hi]) in [("heavy_kg", self.heavy_kg), ("light_kg", self.light_kg)] {
            if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo <= hi) {
                return bad(
                    field,
                    format!("[{lo}, {hi}]"),
                    "must be [low, high] kg with 0 < low <= high",
                );
            }
        }
        self.params.validate()?;
        self.scene.validate()?;
        crate::params::check_acting(&self.set_names(), &self.controllers)?;
        for n in &self.networks {
            if !self.controllers.contains(&n.variant) {
                return Err(LabError::Usage(format!(
                    "--network {}={}: the {} controller is not among the controllers run ({}); it would be ignored",
                    n.variant.name(),
                    n.path,
                    n.variant.name(),
                    crate::params::controller_names(&self.controllers)
                )));
            }
        }
        for (i, s) in self.sweeps.iter().enumerate() {
            let flag = if s.is_scene() { "--scene-set" } else { "--set" };
            let field = format!("{flag} {}", s.name);
            if self.sweeps[..i].iter().any(|o| o.name == s.name) {
                return bad(&field, s.name.clone(), "is swept twice");
            }
            if s.values.is_empty() {
                return bad(&field, "[]".into(), "needs at least one value");
            }
            for (j, &v) in s.values.iter().enumerate() {
                if s.is_scene() {
                    crate::params::set_scene(&mut self.scene.clone(), &s.name, v)?;
                } else {
                    set_param(&mut self.params.clone(), &s.name, v)?;
                }
                if s.values[..j].contains(&v) {
                    return bad(&field, v.to_string(), "is listed twice");
                }
            }
        }
        if let Some(shard) = self.shard {
            shard.check()?;
        }
        Ok(())
    }

    /// Controller parameters that differ from the defaults or are swept
    /// (scene parameters act on every controller).
    pub fn set_names(&self) -> Vec<&str> {
        let d = ControllerParams::default();
        let mut names: Vec<&str> = pnp::PARAM_NAMES
            .iter()
            .map(|(n, _)| *n)
            .filter(|n| self.params.get(n) != d.get(n))
            .collect();
        for s in self.sweeps.iter().filter(|s| !s.is_scene()) {
            if !names.contains(&s.name.as_str()) {
                names.push(&s.name);
            }
        }
        names
    }

    /// Notes on parameters that act on some of the controllers only
    /// (validated configurations; the others run without them).
    pub fn notes(&self) -> Vec<String> {
        crate::params::check_acting(&self.set_names(), &self.controllers).unwrap_or_default()
    }

    /// The sweep point whose trials controller `c` at point `p` repeats:
    /// `p` with every sweep that does not act on the controller at its first
    /// value. Trials at a point other than their representative are identical
    /// to the representative's and are not run again.
    pub fn representative(&self, c: usize, p: usize) -> usize {
        let points = self.sweep_points();
        let variant = self.controllers[c];
        let rep: Vec<f64> = self
            .sweeps
            .iter()
            .zip(&points[p])
            .map(|(s, &v)| {
                if crate::params::acts(&s.name, variant) {
                    v
                } else {
                    s.values[0]
                }
            })
            .collect();
        points.iter().position(|q| *q == rep).unwrap_or(p)
    }

    /// What a run's tables and figures show a line for, in order: each
    /// controller (its index and variant) at each sweep point (its index
    /// and values) that is its own [`representative`](Self::representative).
    pub fn shown_points(&self) -> Vec<(usize, Variant, usize, Vec<f64>)> {
        let points = self.sweep_points();
        let mut out = Vec::new();
        for (c, &variant) in self.controllers.iter().enumerate() {
            for (p, point) in points.iter().enumerate() {
                if self.representative(c, p) == p {
                    out.push((c, variant, p, point.clone()));
                }
            }
        }
        out
    }

    /// The points of the sweeps' cartesian product (first sweep outermost),
    /// each a value per sweep; one empty point without sweeps.
    pub fn sweep_points(&self) -> Vec<Vec<f64>> {
        let mut points = vec![Vec::new()];
        for s in &self.sweeps {
            points = points
                .into_iter()
                .flat_map(|p| {
                    s.values.iter().map(move |&v| {
                        let mut q = p.clone();
                        q.push(v);
                        q
                    })
                })
                .collect();
        }
        points
    }

    /// The controller parameters at one sweep point (its values in sweep
    /// order; the scene sweeps' values are [`Self::scene_at`]'s). An unknown
    /// name, an out-of-range value or a point of the wrong length is an
    /// error naming it.
    pub fn params_at(&self, point: &[f64]) -> Result<ControllerParams, LabError> {
        self.check_point(point)?;
        let mut params = self.params.clone();
        for (s, &v) in self.sweeps.iter().zip(point) {
            if !s.is_scene() {
                set_param(&mut params, &s.name, v)?;
            }
        }
        Ok(params)
    }

    /// The scene at one sweep point: [`Self::scene`] with the values of the
    /// scene sweeps applied (errors as [`Self::params_at`]'s).
    pub fn scene_at(&self, point: &[f64]) -> Result<SceneParams, LabError> {
        self.check_point(point)?;
        let mut scene = self.scene.clone();
        for (s, &v) in self.sweeps.iter().zip(point) {
            if s.is_scene() {
                crate::params::set_scene(&mut scene, &s.name, v)?;
            }
        }
        Ok(scene)
    }

    fn check_point(&self, point: &[f64]) -> Result<(), LabError> {
        if point.len() != self.sweeps.len() {
            return Err(LabError::Config {
                field: "sweep point".into(),
                value: format!("{point:?}"),
                rule: format!("must have one value per sweep ({})", self.sweeps.len()),
            });
        }
        Ok(())
    }

    /// Trials of the whole experiment (all shards).
    pub fn total_trials(&self) -> usize {
        self.controllers.len()
            * self.sweep_points().len()
            * self.reps as usize
            * GROUPS as usize
            * self.objects as usize
    }
}

/// Parses controller names (`position`, `velocity`, `modulated`).
pub fn parse_controllers<S: AsRef<str>>(names: &[S]) -> Result<Vec<Variant>, LabError> {
    names
        .iter()
        .map(|n| {
            let n = n.as_ref().trim();
            n.parse::<Variant>().map_err(|_| LabError::Config {
                field: "controllers".into(),
                value: n.into(),
                rule: "unknown controller (choose position, velocity or modulated)".into(),
            })
        })
        .collect()
}

/// Parses `NAME=VALUE` (one value) for `flag`, as [`parse_sweep`] does.
pub fn parse_single(s: &str, flag: &str) -> Result<(String, f64), LabError> {
    let sweep = parse_sweep(s, flag)?;
    match sweep.values[..] {
        [v] => Ok((sweep.name, v)),
        _ => Err(LabError::Config {
            field: format!("{flag} {}", sweep.name),
            value: s.split_once('=').map_or(s, |(_, v)| v).trim().into(),
            rule: "takes one value in a trial (sweeps are for `snsgrasp experiment`)".into(),
        }),
    }
}

/// Sets a parameter by name; unknown names and out-of-range values are errors.
pub fn set_param(params: &mut ControllerParams, name: &str, value: f64) -> Result<(), LabError> {
    params.set(name, value).map_err(LabError::Pnp)
}

/// Builds a trial's spec from the same sources as an experiment: an optional
/// experiment config file (its `[params]` and `[scene]` tables and `noise`;
/// sweeps are refused), then `--set NAME=VALUE` and `--scene-set NAME=VALUE`
/// assignments, with the experiment's messages. A controller parameter that
/// does not act on `variant` is refused.
pub fn configure_trial(
    variant: Variant,
    config: Option<&Path>,
    sets: &[String],
    scene_sets: &[String],
) -> Result<crate::trial::TrialSpec, LabError> {
    let mut cfg = match config {
        Some(p) => ExperimentConfig::from_toml_file(p)?,
        None => ExperimentConfig::default(),
    };
    if let Some(s) = cfg.sweeps.first() {
        let table = if s.is_scene() { "[scene]" } else { "[params]" };
        return Err(LabError::Config {
            field: format!("{table} {}", s.name),
            value: format!("{:?}", s.values),
            rule: "a trial runs one value; sweeps are for `snsgrasp experiment`".into(),
        });
    }
    for s in sets {
        let (name, value) = parse_single(s, "--set")?;
        set_param(&mut cfg.params, &name, value)?;
    }
    for s in scene_sets {
        let (name, value) = parse_single(s, "--scene-set")?;
        crate::params::set_scene(&mut cfg.scene, &name, value)?;
    }
    crate::params::check_acting(&cfg.set_names(), &[variant])?;
    let mut spec = crate::trial::TrialSpec::new(variant, SceneParams::default().object_mass_kg);
    spec.params = cfg.params;
    spec.scene = cfg.scene;
    spec.noise_m = cfg.noise_m;
    Ok(spec)
}

/// The `[params]` table of config file `path` as `NAME=VALUE` settings:
/// the values that differ from the defaults, in [`pnp::PARAM_NAMES`]'
/// order, each written exactly (`{:?}`), for a command whose parameters
/// start elsewhere and are set one by one (`rig run --config`, which reads
/// the `params.toml` that `tune` writes). A sweep (a list value) is
/// refused naming it: a run takes one value.
pub fn params_settings(path: &Path) -> Result<Vec<String>, LabError> {
    let cfg = ExperimentConfig::from_toml_file(path)?;
    if let Some(s) = cfg.sweeps.first() {
        let table = if s.is_scene() { "[scene]" } else { "[params]" };
        return Err(LabError::ConfigFile {
            path: path.to_path_buf(),
            message: format!(
                "{table} {} = {:?}: a run takes one value; sweeps are for `snsgrasp experiment`",
                s.name, s.values
            ),
        });
    }
    if cfg.scene != SceneParams::default() || cfg.noise_m != 0.0 {
        return Err(LabError::ConfigFile {
            path: path.to_path_buf(),
            message: "a [scene] table or noise: a rig run takes only [params] from --config; give the scene with --scene-config".into(),
        });
    }
    let d = ControllerParams::default();
    Ok(pnp::PARAM_NAMES
        .iter()
        .filter_map(|&(name, _)| {
            let v = cfg.params.get(name)?;
            (Some(v.to_bits()) != d.get(name).map(f64::to_bits)).then(|| format!("{name}={v:?}"))
        })
        .collect())
}

/// The options of `snsgrasp experiment` (and `snsgrasp.experiment` in
/// Python): each one given overrides the config file's value.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ExperimentOptions {
    /// `--config`: the TOML file over the defaults.
    pub config: Option<std::path::PathBuf>,
    /// `--controllers`, comma-separated.
    pub controllers: Option<String>,
    pub reps: Option<u32>,
    pub objects: Option<u32>,
    pub seed: Option<u64>,
    /// `--noise` (m).
    pub noise: Option<f64>,
    /// `--threads` (0 = all cores); not part of the configuration.
    pub threads: Option<usize>,
    /// `--set NAME=VALUE` (one value sets, several sweep).
    pub set: Vec<String>,
    /// `--scene-set NAME=VALUE` (one value sets, several sweep).
    pub scene_set: Vec<String>,
    /// `--shard I/N`.
    pub shard: Option<String>,
    /// `--network VARIANT=FILE`.
    pub network: Vec<String>,
}

/// Most worker threads an experiment takes.
pub const MAX_THREADS: usize = 1024;

impl ExperimentOptions {
    /// The validated configuration: the config file (or the defaults) with
    /// every given option applied, in the order above; also refuses a
    /// `threads` above [`MAX_THREADS`].
    pub fn resolve(&self) -> Result<ExperimentConfig, LabError> {
        let mut cfg = match &self.config {
            Some(p) => ExperimentConfig::from_toml_file(p)?,
            None => ExperimentConfig::default(),
        };
        if let Some(c) = &self.controllers {
            let names: Vec<&str> = c.split(',').collect();
            cfg.controllers = parse_controllers(&names)?;
        }
        cfg.reps = self.reps.unwrap_or(cfg.reps);
        cfg.objects = self.objects.unwrap_or(cfg.objects);
        cfg.seed = self.seed.unwrap_or(cfg.seed);
        cfg.noise_m = self.noise.unwrap_or(cfg.noise_m);
        for s in &self.set {
            let sweep = parse_sweep(s, "--set")?;
            if let [v] = sweep.values[..] {
                set_param(&mut cfg.params, &sweep.name, v).map_err(|e| LabError::Flag {
                    flag: format!("--set {s}"),
                    source: Box::new(e),
                })?;
            } else {
                cfg.sweeps.push(sweep);
            }
        }
        for s in &self.scene_set {
            let sweep = parse_sweep(s, "--scene-set")?;
            if let [v] = sweep.values[..] {
                crate::params::set_scene(&mut cfg.scene, &sweep.name, v)?;
            } else {
                cfg.sweeps.push(sweep);
            }
        }
        cfg.shard = self.shard.as_deref().map(str::parse::<Shard>).transpose()?;
        for arg in &self.network {
            let file = NetworkFile::from_arg(arg)?;
            if cfg.networks.iter().any(|n| n.variant == file.variant) {
                return Err(LabError::Usage(format!(
                    "--network {arg}: a second network for the same controller"
                )));
            }
            cfg.networks.push(file);
        }
        cfg.validate()?;
        if let Some(t) = self.threads {
            if t > MAX_THREADS {
                return Err(LabError::Usage(format!(
                    "--threads = {t} must be at most {MAX_THREADS} (0 = all cores)"
                )));
            }
        }
        Ok(cfg)
    }
}
