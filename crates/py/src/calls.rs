//! Every call the Python module makes into the snsgrasp crates, in plain
//! Rust (no Python types): load and compile networks, run them, build the
//! grasper scene, run trials and experiments. Errors are `anyhow` chains
//! with the same contexts as the `snsgrasp` command line, so a Python
//! `ValueError` reads exactly like the CLI's `error:` line.
//!
//! This is the only file that names items of `sns`, `grasper`, `pnp`,
//! `train` and `lab`; when their public APIs move, this is what follows them.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use serde_json::Value;

pub use grasper::{Command, Env, Observation, SceneParams};
pub use sns::{Network, NetworkSpec, NeuronSpec, SpikeSpec, SpikingSynapseSpec, State, Var};

/// The error and its causes, once each, as the CLI prints them.
pub fn chain(e: &anyhow::Error) -> String {
    lab::error_chain(e.as_ref())
}

/// A validated network description and its compiled form.
pub struct Compiled {
    pub spec: NetworkSpec,
    pub net: Network,
}

/// Reads a network file as `snsgrasp simulate` does; `dt` overrides the file's.
pub fn load_network(path: &Path, dt: Option<f64>) -> Result<Compiled> {
    let spec = NetworkSpec::load(path)?;
    compile(spec, dt, &path.display().to_string())
}

/// Parses a network from TOML text; messages call it `label`.
pub fn parse_network(text: &str, dt: Option<f64>, label: &str) -> Result<Compiled> {
    let spec = NetworkSpec::from_toml_str(text).with_context(|| label.to_string())?;
    compile(spec, dt, label)
}

/// Validates and compiles a spec at `dt` (or the spec's own), with the CLI's messages.
pub fn compile(mut spec: NetworkSpec, dt: Option<f64>, label: &str) -> Result<Compiled> {
    let dt = spec.resolve_dt(dt).with_context(|| label.to_string())?;
    let net = sns::compile(&spec, dt).with_context(|| format!("{label} at dt = {dt} s"))?;
    spec.dt = Some(dt);
    Ok(Compiled { spec, net })
}

/// Draws `spec` as a layered diagram (the controller's layers when its
/// neurons are the controller's) to `path`, `.svg` or `.png`, as
/// `snsgrasp draw-network` does.
pub fn draw_network(spec: &NetworkSpec, path: &Path, title: &str) -> Result<()> {
    lab::network_figure::draw_network(spec, title, path)
        .with_context(|| format!("Network.draw({})", path.display()))
}

/// `y`, `h`, `a` or `s` (spikes).
pub fn parse_var(name: &str) -> Result<Var> {
    match name {
        "y" => Ok(Var::Y),
        "h" => Ok(Var::H),
        "a" => Ok(Var::A),
        "s" => Ok(Var::S),
        _ => bail!("record = {name:?} is not a variable (choose y, h, a or s)"),
    }
}

/// Runs `batch` independent copies of `net` from its initial state through
/// `steps` steps each. `x` holds `[batch, rows, inputs]` row-major with
/// `rows >= steps` (None: zero inputs); returns per `vars[k]` the values
/// `[batch, steps, neurons]`. A recording that cannot be allocated is
/// refused before the first step with its number of values per variable
/// (`None`: more than `usize` counts).
pub fn simulate(
    net: &Network,
    x: Option<(&[f64], usize)>,
    batch: usize,
    steps: usize,
    vars: &[Var],
) -> Result<Vec<Vec<f64>>, Option<usize>> {
    let (n, nin) = (net.len(), net.input_names().len());
    let zeros = vec![0.0; nin];
    let len = batch
        .checked_mul(steps)
        .and_then(|v| v.checked_mul(n))
        .filter(|&v| v.checked_mul(std::mem::size_of::<f64>()).is_some())
        .ok_or(None)?;
    let mut out: Vec<Vec<f64>> = vars
        .iter()
        .map(|_| crate::rows::take(len).ok_or(Some(len)))
        .collect::<Result<_, _>>()?;
    for b in 0..batch {
        let mut s = net.state();
        for t in 0..steps {
            let xt = match x {
                Some((x, rows)) => &x[(b * rows + t) * nin..(b * rows + t + 1) * nin],
                None => &zeros,
            };
            net.step(&mut s, xt);
            for (o, &v) in out.iter_mut().zip(vars) {
                o.extend_from_slice(s.var(v));
            }
        }
    }
    Ok(out)
}

/// The grasper scene with the parameters of `overrides` set, by the names
/// `--scene-set` and a `[scene]` table take (`scene::SCENE_PARAMS`), and
/// `mass_kg` and `noise` (the box mass in kg and the sensor noise in m, as
/// a trial takes them). An unknown name or a value that is not a number is
/// refused, naming it; a refused value names the parameter, its limit and
/// the rule.
pub fn scene_params(overrides: &serde_json::Map<String, Value>) -> Result<SceneParams> {
    let mut p = SceneParams::default();
    for (k, v) in overrides {
        let known = || {
            let mut names: Vec<&str> = grasper::SCENE_PARAMS.iter().map(|i| i.name).collect();
            names.extend(["mass_kg", "noise"]);
            names.join(", ")
        };
        if !(SceneParams::is_named(k) || k == "mass_kg" || k == "noise") {
            bail!("unknown scene parameter {k:?} (known: {})", known());
        }
        let Some(x) = v.as_f64() else {
            bail!("scene parameter {k} = {v}: must be a number");
        };
        match k.as_str() {
            "mass_kg" if !(x.is_finite() && x > 0.0) => bail!("mass_kg = {x}: must be > 0 kg"),
            "mass_kg" => p.object_mass_kg = x,
            "noise" if !(x.is_finite() && x >= 0.0) => bail!("noise = {x}: must be >= 0 m"),
            "noise" => p.gripper_noise_m = x,
            _ => {
                if let Some(r) = p.set_named(k, x) {
                    r?;
                }
            }
        }
    }
    p.validate()?;
    Ok(p)
}

/// The scene parameters as JSON.
pub fn scene_json(p: &SceneParams) -> String {
    serde_json::to_string(p).unwrap_or_default()
}

/// The grasper environment of `p` (validated by `Env::new`).
pub fn new_env(p: SceneParams) -> Result<Env> {
    Ok(Env::new(p)?)
}

/// Per experiment line: label, trials, successes.
pub type LineCounts = Vec<(String, usize, usize)>;

/// Visits the fields of an observation in declaration order: every
/// numeric one as a slice (a scalar is one value), every boolean as a flag.
/// The destructuring names every field, so a field added to `Observation`
/// does not compile here until it is placed.
fn visit_observation(
    obs: &Observation,
    mut num: impl FnMut(&'static str, &[f64]),
    mut flag: impl FnMut(&'static str, bool),
) {
    let Observation {
        time_s,
        gantry_m,
        sensed_gantry_m,
        jaw_contact_forces_n,
        sensed_jaw_forces_n,
        jaw_positions_m,
        object_position_m,
        object_rotation,
        floor_push_n,
        touch_n,
        sensed_touch_n,
        z_stalled,
        diverged,
    } = obs;
    num("time_s", std::slice::from_ref(time_s));
    num("gantry_m", gantry_m);
    num("sensed_gantry_m", sensed_gantry_m);
    num("jaw_contact_forces_n", jaw_contact_forces_n);
    num("sensed_jaw_forces_n", sensed_jaw_forces_n);
    num("jaw_positions_m", jaw_positions_m);
    num("object_position_m", object_position_m);
    num("object_rotation", object_rotation);
    num("floor_push_n", std::slice::from_ref(floor_push_n));
    num("touch_n", touch_n);
    num("sensed_touch_n", sensed_touch_n);
    flag("z_stalled", *z_stalled);
    flag("diverged", *diverged);
}

/// The observation's numbers in field order (the vector of
/// [`observation_names`]) and its flags.
pub fn flatten_observation(obs: &Observation) -> (Vec<f64>, [(&'static str, bool); 2]) {
    let mut nums = Vec::with_capacity(32);
    let mut flags = [("", false); 2];
    let mut k = 0;
    visit_observation(
        obs,
        |_, v| nums.extend_from_slice(v),
        |name, b| {
            flags[k] = (name, b);
            k += 1;
        },
    );
    (nums, flags)
}

/// Names of the entries of [`flatten_observation`]'s vector (arrays as `name[i]`).
pub fn observation_names() -> Result<Vec<String>> {
    let obs = Env::new(SceneParams::default())?.reset(0);
    let mut names = Vec::new();
    visit_observation(
        &obs,
        |name, v| {
            if v.len() == 1 {
                names.push(name.to_string());
            } else {
                names.extend((0..v.len()).map(|i| format!("{name}[{i}]")));
            }
        },
        |_, _| {},
    );
    Ok(names)
}

/// Constants of the success test of a trial (lab::trial), for a per-step reward.
pub fn success_rule() -> [(&'static str, f64); 5] {
    [
        ("trial_s", lab::trial::TRIAL_S),
        ("success_radius_m", lab::trial::SUCCESS_RADIUS_M),
        ("settle_s", lab::trial::SETTLE_S),
        ("released_force_n", lab::trial::RELEASED_FORCE_N),
        ("resting_tolerance_m", lab::trial::RESTING_TOLERANCE_M),
    ]
}

/// Controller variant and parameters as `--controller`, `--config` and
/// `--set NAME=VALUE` give them.
pub fn resolve_controller(
    controller: &str,
    config: Option<&Path>,
    set: &[String],
) -> Result<(pnp::Variant, pnp::ControllerParams)> {
    let variant: pnp::Variant = controller.parse()?;
    let spec = lab::experiment::configure_trial(variant, config, set, &[])?;
    Ok((variant, spec.params))
}

/// The exact controller network a trial runs (as `export-network` writes it).
pub fn controller_network(
    controller: &str,
    config: Option<&Path>,
    set: &[String],
) -> Result<Compiled> {
    let (variant, params) = resolve_controller(controller, config, set)?;
    let spec = pnp::build(variant, &params);
    compile(
        spec,
        Some(SceneParams::default().dt_s),
        &format!("{variant} controller"),
    )
}

/// A column of a trace: numbers, or text.
pub enum Column {
    Num(Vec<f64>),
    Text(Vec<String>),
}

/// What `snsgrasp.trial` returns.
pub struct TrialOut {
    pub summary: String,
    pub trace: Vec<(String, Column)>,
    pub input_names: Vec<String>,
    pub inputs: Vec<f64>,
    pub neuron_names: Vec<String>,
    pub neurons: Vec<f64>,
    /// Per step: each jaw's pad travel (m, 0 = open), `[steps * 3]`.
    pub jaw_travel_m: Vec<f64>,
    /// Per step: the box's orientation (x, y, z, w), `[steps * 4]`.
    pub object_rotation: Vec<f64>,
    /// The trial's scene parameters as JSON (the geometry of a replay).
    pub scene: String,
    pub steps: usize,
}

/// Arguments of a trial, as `snsgrasp trial` takes them.
pub struct TrialArgs {
    pub controller: String,
    pub config: Option<PathBuf>,
    pub set: Vec<String>,
    pub mass_kg: f64,
    pub seed: u64,
    pub noise_m: f64,
}

/// Runs one trial and records it; with `out`, also writes the files of
/// `snsgrasp trial --out` (from the same run).
pub fn trial(a: &TrialArgs, out: Option<&Path>) -> Result<TrialOut> {
    let variant: pnp::Variant = a.controller.parse()?;
    let mut spec = lab::experiment::configure_trial(variant, a.config.as_deref(), &a.set, &[])?;
    if !(a.mass_kg.is_finite() && a.mass_kg > 0.0) {
        bail!("--mass = {} must be a positive number of kg", a.mass_kg);
    }
    if !(a.noise_m.is_finite() && a.noise_m >= 0.0) {
        bail!("--noise = {} must be >= 0 m", a.noise_m);
    }
    spec.mass_kg = a.mass_kg;
    spec.seed = a.seed;
    spec.noise_m = a.noise_m;
    let (summary, rec) = match out {
        Some(dir) => {
            let (summary, rec, _) = lab::trial::write_trial_recorded(&spec, dir)?;
            (summary, rec)
        }
        None => {
            let (summary, rec) = lab::trial::run(&spec, true)?;
            (summary, rec.unwrap_or_default())
        }
    };
    let mut trace: Vec<(String, Column)> = Vec::new();
    for (r, row) in rec.trace.iter().enumerate() {
        let Ok(Value::Object(m)) = serde_json::to_value(row) else {
            continue;
        };
        for (c, (k, v)) in m.into_iter().enumerate() {
            if r == 0 {
                let col = match v {
                    Value::String(_) => Column::Text(Vec::new()),
                    _ => Column::Num(Vec::new()),
                };
                trace.push((k, col));
            }
            match (&mut trace[c].1, v) {
                (Column::Text(t), Value::String(s)) => t.push(s),
                (Column::Num(n), Value::Bool(b)) => n.push(f64::from(u8::from(b))),
                (Column::Num(n), v) => n.push(v.as_f64().unwrap_or(f64::NAN)),
                (Column::Text(t), v) => t.push(v.to_string()),
            }
        }
    }
    Ok(TrialOut {
        summary: serde_json::to_string(&summary)?,
        trace,
        input_names: pnp::INPUTS.iter().map(|s| s.to_string()).collect(),
        inputs: rec.inputs.iter().flatten().copied().collect(),
        neuron_names: pnp::build(variant, &spec.params)
            .neuron_names()
            .iter()
            .map(|s| s.to_string())
            .collect(),
        neurons: rec.neurons.iter().flatten().copied().collect(),
        jaw_travel_m: rec.poses.iter().flat_map(|p| p.jaw_travel_m).collect(),
        object_rotation: rec.poses.iter().flat_map(|p| p.object_rotation).collect(),
        scene: scene_json(&spec.scene()),
        steps: rec.trace.len(),
    })
}

pub use lab::experiment::ExperimentOptions;

/// Runs the Fig. 5 / Table 1 protocol into `out` (the CLI's files, resumable
/// there); returns per line (label, trials, successes) and the trials run
/// now and resumed.
pub fn experiment(a: &ExperimentOptions, out: &Path) -> Result<(LineCounts, usize, usize)> {
    use lab::experiment::{self, RunOptions};
    let cfg = a.resolve()?;
    let report = experiment::run(
        &cfg,
        out,
        &RunOptions {
            threads: a.threads,
            ..RunOptions::default()
        },
        &|_| {},
    )
    .with_context(|| format!("experiment into {}", out.display()))?;
    let lines = report
        .lines
        .iter()
        .map(|l| (l.label.clone(), l.trials, l.successes))
        .collect();
    Ok((lines, report.ran, report.resumed))
}

/// The random network of `snsgrasp bench sns` (neurons, density, seed) at dt = 1/240 s.
pub fn random_network(neurons: usize, density: f64, seed: u64) -> Result<Compiled> {
    let spec = sns::bench::random_spec(neurons, density, seed)?;
    compile(spec, Some(1.0 / 240.0), "random network")
}

/// The network of a training run: a file (as the CLI takes it) or a
/// description built in Python (named `<network>` in messages).
pub enum TrainNet {
    File(PathBuf),
    Spec(Box<NetworkSpec>),
}

/// Training data: a CSV file, or CSV text (from numpy arrays) named `path`.
pub struct TrainData {
    pub path: PathBuf,
    pub text: Option<String>,
}

impl TrainData {
    fn source(&self) -> lab::fit::DataSource<'_> {
        match &self.text {
            Some(text) => lab::fit::DataSource::Text {
                path: &self.path,
                text,
            },
            None => lab::fit::DataSource::File(&self.path),
        }
    }
}

/// The hyper-parameters of `snsgrasp train` (`--epochs` ... `--seed`).
pub struct FitArgs {
    pub epochs: usize,
    pub batch: usize,
    pub lr: f64,
    pub optimizer: String,
    pub lr_decay: f64,
    pub clip_grad: Option<f64>,
    pub seed: u64,
    /// `last` or `best` (`--keep`).
    pub keep: String,
}

impl FitArgs {
    fn params(&self) -> Result<train::FitParams> {
        let optimizer = match self.optimizer.as_str() {
            "adam" => train::OptimizerKind::Adam,
            "nadam" => train::OptimizerKind::NAdam,
            o => bail!("--optimizer = {o:?} is not an optimizer (choose adam or nadam)"),
        };
        let keep: train::Keep = self
            .keep
            .parse()
            .map_err(|e: String| anyhow::anyhow!("{e}"))?;
        Ok(train::FitParams {
            epochs: self.epochs,
            batch: self.batch,
            lr: self.lr,
            optimizer,
            lr_decay: self.lr_decay,
            clip_grad: self.clip_grad,
            seed: self.seed,
            keep,
        })
    }
}

/// The plan of `snsgrasp gradient` / `train` (`lab::fit::TrainPlan`).
fn train_plan(
    net: TrainNet,
    data: &TrainData,
    val: Option<&TrainData>,
    learn: &str,
    params: train::FitParams,
) -> Result<lab::fit::TrainPlan> {
    params.validate()?; // before any file, as TrainPlan::new
    let (label, spec) = match net {
        TrainNet::File(p) => {
            let spec = NetworkSpec::load(&p)?;
            (p, spec)
        }
        TrainNet::Spec(s) => (PathBuf::from("<network>"), *s),
    };
    let val = val.map(TrainData::source);
    Ok(lab::fit::TrainPlan::from_parts(
        &label,
        spec,
        data.source(),
        val,
        learn,
        params,
    )?)
}

/// `snsgrasp gradient NET --data D --learn IDS`: its JSON line.
pub fn gradient(net: TrainNet, data: &TrainData, learn: &str) -> Result<String> {
    let plan = train_plan(net, data, None, learn, train::FitParams::default())?;
    Ok(plan.gradient_json()?)
}

/// One epoch of a training history.
pub struct EpochRow {
    pub epoch: usize,
    pub loss: f64,
    pub val_loss: Option<f64>,
    pub batch_loss: f64,
    pub seconds: f64,
    pub lr: f64,
    /// Whether this epoch's parameters are the trained network's.
    pub kept: bool,
}

/// What `snsgrasp.train` returns: the trained network, `report.json`, the history.
pub struct TrainOut {
    pub net: Compiled,
    pub report: String,
    pub history: Vec<EpochRow>,
}

/// `snsgrasp train`: trains; with `out`, writes the CLI's files there.
pub fn train(
    net: TrainNet,
    data: &TrainData,
    val: Option<&TrainData>,
    learn: &str,
    fit: &FitArgs,
    out: Option<&Path>,
) -> Result<TrainOut> {
    let plan = train_plan(net, data, val, learn, fit.params()?)?;
    let t = lab::fit::run_training(&plan, |_| {})?;
    let kept = t.report.kept_epoch;
    if let Some(dir) = out {
        lab::fit::write_trained(&t, dir)?;
    }
    let label = plan.net_path.display().to_string();
    Ok(TrainOut {
        net: compile(t.spec, Some(plan.dt), &format!("trained {label}"))?,
        report: serde_json::to_string(&t.report)?,
        history: t
            .history
            .iter()
            .map(|e| EpochRow {
                epoch: e.epoch,
                loss: e.loss,
                val_loss: e.val_loss,
                batch_loss: e.batch_loss,
                seconds: e.seconds,
                lr: e.lr,
                kept: e.epoch == kept,
            })
            .collect(),
    })
}

pub use lab::tune::{EvalResult, TuneOptions};

/// The checked spec of `snsgrasp tune`'s options, as TOML text: what every
/// evaluation needs, with no file left to read (the scene and the starting
/// parameters are resolved), so it can be sent to another process or
/// machine. TOML, not JSON: its numbers read back to the same bits (the
/// `toml` crate parses floats with the standard library's correctly
/// rounded parser), so every evaluation sees the spec `tune` checked.
pub fn tune_spec(o: &TuneOptions) -> Result<String> {
    let spec = o.spec().context("tune")?;
    toml::to_string(&spec).context("tune: the spec as TOML")
}

/// A spec written by [`tune_spec`].
pub fn parse_tune_spec(text: &str) -> Result<lab::tune::TuneSpec> {
    toml::from_str(text).context("tune: spec is not a spec written by snsgrasp.tuning.tune_spec")
}

/// One evaluation (`lab::tune::evaluate`): a pure function of spec and candidate.
pub fn tune_eval(spec: &str, candidate: &[f64]) -> Result<EvalResult> {
    let spec = parse_tune_spec(spec)?;
    lab::tune::evaluate(&spec, candidate).context("tune: evaluation")
}

/// A tuning run driven from Python (`lab::tune::Session`).
pub struct TuneSession {
    pub session: Option<lab::tune::Session>,
}

/// Opens a session of `spec`, resuming `out`'s journal when given.
pub fn tune_open(spec: &str, out: Option<&Path>) -> Result<TuneSession> {
    let spec = parse_tune_spec(spec)?;
    let session = lab::tune::Session::open(&spec, out).with_context(|| match out {
        Some(o) => format!("tune into {}", o.display()),
        None => "tune".into(),
    })?;
    Ok(TuneSession {
        session: Some(session),
    })
}

impl TuneSession {
    fn get(&mut self) -> Result<&mut lab::tune::Session> {
        self.session
            .as_mut()
            .context("tune: this session is finished (finish() was called)")
    }

    pub fn finished(&mut self) -> Result<bool> {
        Ok(self.get()?.finished())
    }

    pub fn pending(&mut self) -> Result<Vec<(usize, Vec<f64>)>> {
        self.get()?.pending().context("tune")
    }

    pub fn put(&mut self, index: usize, r: EvalResult) -> Result<()> {
        self.get()?.put(index, r).context("tune")
    }

    pub fn evaluate_pending(&mut self, threads: Option<usize>) -> Result<()> {
        self.get()?.evaluate_pending(threads).context("tune")
    }

    /// Finishes (writing the folder's files) and returns JSON of `report`
    /// (`report.json`), `evals` (the rows of `evals.csv`, by column) and
    /// `params_toml` (the text of `params.toml`).
    pub fn finish(&mut self) -> Result<String> {
        let session = self
            .session
            .take()
            .context("tune: finish() was called already")?;
        let tuner = session.tuner();
        let spec = tuner.spec().clone();
        let evals: Vec<serde_json::Map<String, Value>> = tuner
            .rows()
            .iter()
            .map(|r| {
                let mut m = serde_json::Map::new();
                m.insert("generation".into(), r.generation.into());
                m.insert("index".into(), r.index.into());
                for (f, &v) in spec.fit.iter().zip(&r.candidate) {
                    m.insert(f.name.clone(), v.into());
                }
                if let Value::Object(res) = serde_json::to_value(r.result).unwrap_or(Value::Null) {
                    m.extend(res);
                }
                m
            })
            .collect();
        let params_toml = match tuner.best() {
            Some(b) => Some(lab::tune::params_toml(&spec, &b.candidate)?),
            None => None,
        };
        let report = session.finish().context("tune")?;
        Ok(serde_json::to_string(&serde_json::json!({
            "report": report,
            "evals": evals,
            "params_toml": params_toml,
        }))?)
    }
}
