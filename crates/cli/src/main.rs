//! `snsgrasp`: parse the command line, run the library, report, set the exit
//! code. Every error is printed once, as a chain, and exits with code 2.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{bail, Context, Result};
use clap::{CommandFactory, FromArgMatches, Parser, Subcommand, ValueEnum};

use crate::stdio::outln;

mod draw_cmd;
mod experiment_cmd;
mod grip_test;
mod layer2_cmd;
mod learn_cmd;
mod legacy_cmd;
mod rig_args;
mod rig_cmd;
mod stdio;
mod train_cmd;
mod tune_cmd;

#[derive(Parser, Debug)]
#[command(
    name = "snsgrasp",
    version,
    about = "Synthetic Nervous Systems with neuromodulation, and the soft grasper they control"
)]
pub(crate) struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Simulate a network file; write one CSV row per step.
    Simulate(SimulateArgs),
    /// Demonstrations of the model (the paper's Fig. 2).
    Demo {
        #[command(subcommand)]
        which: Demo,
    },
    /// One closed-loop pick-and-place trial (the paper's Fig. 4).
    Trial(TrialArgs),
    /// Write the exact controller network a trial runs, as TOML.
    ExportNetwork(ExportArgs),
    /// Draw a network file or a controller as a layered diagram (the paper's Fig. 3), SVG or PNG.
    DrawNetwork(draw_cmd::DrawArgs),
    /// Close the jaws on the box with a given squeeze, lift 0.1 m, hold 2 s: held or slipped?
    GripTest(grip_test::GripTestArgs),
    /// The Fig. 5 / Table 1 protocol: many trials over light and heavy boxes (resumable, shardable).
    Experiment(experiment_cmd::ExperimentArgs),
    /// Trials one after another on a box sequence, the network's learned values carried from each to the next (resumable).
    Learn(learn_cmd::LearnArgs),
    /// Join the outputs of `experiment --shard` runs into those of one run.
    Merge(experiment_cmd::MergeArgs),
    /// Search controller parameters (CMA-ES) for the best objective over closed-loop trials (resumable).
    Tune(tune_cmd::TuneArgs),
    /// The loss of a network on data and its gradient, as one JSON object.
    Gradient(train_cmd::GradientArgs),
    /// Fit a network's parameters to data by gradient descent (BPTT, Adam/NAdam).
    Train(train_cmd::TrainArgs),
    /// The authors' training of sensory layer 2: data, untrained network, install.
    Layer2 {
        #[command(subcommand)]
        which: layer2_cmd::Layer2,
    },
    /// Every controller and scene parameter: default, unit, range, the controllers it acts on, meaning.
    Params(ParamsArgs),
    /// The hardware path: run a rig, serve a virtual rig, replay, the hardware trials.
    Rig {
        #[command(subcommand)]
        which: rig_cmd::Rig,
    },
    /// Speed measurements, printed as one JSON object.
    Bench {
        #[command(subcommand)]
        which: Bench,
    },
}

#[derive(clap::Args, Debug)]
struct SimulateArgs {
    /// Network file (TOML).
    net: PathBuf,
    /// Input CSV: a column per input name, a row per step.
    #[arg(long)]
    input: Option<PathBuf>,
    /// Output CSV: `step,<neuron names>`.
    #[arg(long)]
    out: PathBuf,
    /// Which variable to record.
    #[arg(long, value_enum, default_value = "y")]
    record: Record,
    /// Time step (s); overrides the file's `dt`.
    #[arg(long)]
    dt: Option<f64>,
    /// Number of steps (default: one per input row; required without --input).
    #[arg(long)]
    steps: Option<usize>,
}

/// Controller selection shared by `trial` and `export-network`.
#[derive(clap::Args, Debug, Clone)]
struct ControllerArgs {
    /// position, velocity, modulated, plastic, stiffness or touch.
    #[arg(long)]
    controller: String,
    /// The experiment's config file: its [params] and [scene] tables and `noise` are used.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Override one controller parameter, NAME=VALUE (repeatable); see `snsgrasp params`.
    #[arg(long = "set", value_name = "NAME=VALUE", allow_hyphen_values = true)]
    set: Vec<String>,
}

impl ControllerArgs {
    fn resolve(&self, scene_sets: &[String]) -> Result<lab::trial::TrialSpec> {
        let variant: pnp::Variant = self.controller.parse()?;
        Ok(lab::experiment::configure_trial(
            variant,
            self.config.as_deref(),
            &self.set,
            scene_sets,
        )?)
    }
}

#[derive(clap::Args, Debug)]
struct ParamsArgs {
    /// List only the parameters that act on this controller.
    #[arg(long)]
    controller: Option<String>,
}

#[derive(clap::Args, Debug)]
struct TrialArgs {
    #[command(flatten)]
    controller: ControllerArgs,
    /// Set one scene parameter, NAME=VALUE (repeatable): friction, box size, start, target, pad pressure, jaw limits...; `snsgrasp params` lists every name with its range.
    #[arg(
        long = "scene-set",
        value_name = "NAME=VALUE",
        allow_hyphen_values = true
    )]
    scene_set: Vec<String>,
    /// Box mass (kg, not g): the jaws hold at most 3 jaws x jaw_max_force_n x jaw-box friction / g (3.06 kg at the defaults); above it a warning says the box will slip.
    #[arg(long, allow_hyphen_values = true)]
    mass: f64,
    /// Seed of the sensor noise.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Std of the Gaussian noise on the sensed gripper position (m) [default: the config's, else 0].
    #[arg(long, allow_hyphen_values = true)]
    noise: Option<f64>,
    /// Run this network file instead of the built one (VARIANT = the --controller).
    #[arg(long = "network", value_name = "VARIANT=FILE")]
    network: Vec<String>,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// Not written by this binary (its build stays lean): given, the trial is refused, naming the Python command that writes the Rerun recording of the --out folder (docs/python.md, "Replay in Rerun").
    #[arg(long, value_name = "FILE.rrd")]
    rerun: Option<PathBuf>,
}

#[derive(clap::Args, Debug)]
struct ExportArgs {
    #[command(flatten)]
    controller: ControllerArgs,
    /// Output network file (TOML).
    #[arg(long)]
    out: PathBuf,
}

#[derive(ValueEnum, Clone, Copy, Debug)]
enum Record {
    Y,
    H,
    A,
    /// Spikes (1 at a step where the neuron spiked, else 0).
    S,
}

#[derive(Subcommand, Debug)]
enum Demo {
    /// Fig. 2C and 2E: enhancement by repeated firing and its decay with the interval.
    Modulation {
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
    },
}

#[derive(Subcommand, Debug)]
enum Bench {
    /// Steps per second of a random sparse network.
    Sns {
        /// Neurons of the random network.
        #[arg(long, default_value_t = 1000)]
        neurons: usize,
        /// Connection probability of each ordered pair, in [0, 1].
        #[arg(long, default_value_t = 0.1)]
        density: f64,
        /// Steps timed.
        #[arg(long, default_value_t = 1000)]
        steps: usize,
        /// Independent states stepped together.
        #[arg(long, default_value_t = 1)]
        batch: usize,
        /// Seed of the random network.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Weight storage: f64 (the arithmetic of record) or f32 (rounded
        /// to f32, f64 arithmetic; half the bytes per synapse).
        #[arg(long, default_value = "f64", value_parser = ["f64", "f32"])]
        storage: String,
        /// Threads stepping the network in parallel (parts of its rows):
        /// 0 = automatic (one per 2^17 synapses, at most one per core).
        #[arg(long, default_value_t = 0)]
        threads: usize,
        /// Step the random spiking network instead (sns::bench::random_spiking_spec,
        /// dt = 0.1 ms; f64 storage).
        #[arg(long)]
        spiking: bool,
    },
    /// Wall time of the scripted 15 s pick-and-place (median over trials).
    Grasper {
        /// Timed runs (after one warm-up run); the medians are reported.
        #[arg(long, default_value_t = 7)]
        trials: usize,
    },
}

/// Every option that takes a value accepts a negative number (`--dt -1`),
/// so the value reaches its check and is refused with the project's message
/// naming it, instead of being taken for an unknown flag.
fn negative_numbers(cmd: clap::Command) -> clap::Command {
    cmd.mut_args(|a| {
        let takes = a.get_action().takes_values();
        a.allow_negative_numbers(takes)
    })
    .mut_subcommands(negative_numbers)
}

fn main() -> ExitCode {
    let matches = negative_numbers(Cli::command()).get_matches();
    let cli = Cli::from_arg_matches(&matches).unwrap_or_else(|e| e.exit());
    match run(cli) {
        Ok(code) => code,
        // The reader of stdout went away (`| head`): nothing more to say.
        Err(e) if stdio::is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", lab::error_chain(e.as_ref()));
            ExitCode::from(2)
        }
    }
}

/// Runs a command; its exit code is success unless it says otherwise (a
/// rig trial that aborted exits 1); an error exits 2.
fn run(cli: Cli) -> Result<ExitCode> {
    if let Command::Rig { which } = &cli.command {
        return rig_cmd::run(which);
    }
    run_command(cli).map(|()| ExitCode::SUCCESS)
}

fn run_command(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Simulate(a) => simulate(a),
        Command::GripTest(a) => grip_test::run(&a),
        Command::Experiment(a) => experiment_cmd::run(&a),
        Command::Merge(a) => experiment_cmd::merge(&a),
        Command::Tune(a) => tune_cmd::run(&a),
        Command::Learn(a) => learn_cmd::run(&a),
        Command::Trial(a) => trial(a),
        Command::Gradient(a) => train_cmd::gradient(&a),
        Command::Layer2 { which } => layer2_cmd::run(&which),
        Command::Rig { .. } => unreachable!("run handles the rig commands"),
        Command::Train(a) => train_cmd::train(&a),
        Command::Params(a) => {
            let only = a
                .controller
                .as_deref()
                .map(str::parse::<pnp::Variant>)
                .transpose()?;
            stdio::write_file(
                std::path::Path::new("-"),
                lab::params::markdown(only).as_bytes(),
            )
        }
        Command::ExportNetwork(a) => {
            let t = a.controller.resolve(&[])?;
            let mut spec = pnp::build(t.variant, &t.params);
            spec.dt = Some(t.scene.dt_s);
            let text = lab::network_doc::annotate(&spec.to_toml_string()?);
            stdio::write_file(&a.out, text.as_bytes())?;
            if !stdio::is_dash(&a.out) {
                eprintln!("wrote {} ({} neurons)", a.out.display(), spec.neurons.len());
            }
            Ok(())
        }
        Command::DrawNetwork(a) => draw_cmd::run(&a),
        Command::Demo {
            which: Demo::Modulation { out },
        } => demo_modulation(&out),
        Command::Bench { which } => bench(which),
    }
}

/// `snsgrasp demo modulation`: Fig. 2C and 2E.
fn demo_modulation(out: &std::path::Path) -> Result<()> {
    let s = lab::demo::write_modulation_demo(out)?;
    let peaks: Vec<String> = s.pattern_peaks.iter().map(|p| format!("{p:.4}")).collect();
    outln!("Fig. 2C peak response per pattern: {}", peaks.join(", "));
    for r in &s.enhancement {
        outln!(
            "Fig. 2E interval {:>5.1} s: enhancement {:>7.1} %",
            r.interval_s,
            r.enhancement_pct
        );
    }
    outln!(
        "wrote {}/fig2.png, fig2.svg, fig2c_trace.csv, fig2e_enhancement.csv, fig2.json",
        out.display()
    );
    Ok(())
}

/// `snsgrasp bench sns|grasper`: one JSON object.
fn bench(which: Bench) -> Result<()> {
    match which {
        Bench::Sns {
            neurons,
            density,
            steps,
            batch,
            seed,
            storage,
            threads,
            spiking,
        } => {
            let storage = match storage.as_str() {
                "f32" => sns::Storage::F32,
                _ => sns::Storage::F64,
            };
            if spiking && storage == sns::Storage::F32 {
                bail!("--spiking steps f64 storage only (drop --storage f32)");
            }
            let r = if spiking {
                lab::bench::sns_spiking_step(neurons, density, steps, batch, seed, threads)?
            } else {
                lab::bench::sns_step(neurons, density, steps, batch, seed, storage, threads)?
            };
            outln!("{}", serde_json::to_string(&r)?);
            Ok(())
        }
        Bench::Grasper { trials } => {
            let r = lab::bench::grasper_scripted(trials)?;
            outln!("{}", serde_json::to_string(&r)?);
            Ok(())
        }
    }
}

fn trial(a: TrialArgs) -> Result<()> {
    if let Some(file) = &a.rerun {
        return Err(rig_cmd::rerun_refused(file, &a.out));
    }
    let mut spec = a.controller.resolve(&a.scene_set)?;
    if !(a.mass.is_finite() && a.mass > 0.0) {
        bail!("--mass = {} must be a positive number of kg", a.mass);
    }
    if let Some(noise) = a.noise {
        if !(noise.is_finite() && noise >= 0.0) {
            bail!("--noise = {noise} must be >= 0 m");
        }
        spec.noise_m = noise;
    }
    spec.mass_kg = a.mass;
    if let Some(w) = spec.mass_warning() {
        eprintln!("warning: --mass {}: {w}", a.mass);
    }
    spec.seed = a.seed;
    for arg in &a.network {
        let file = lab::experiment::NetworkFile::from_arg(arg)?;
        if file.variant != spec.variant {
            bail!(
                "--network {arg}: this trial runs the {:?} controller",
                spec.variant
            );
        }
        spec.network = Some(std::sync::Arc::new(file.spec));
    }
    let (s, files) = lab::trial::write_trial(&spec, &a.out)?;
    outln!("{}", serde_json::to_string_pretty(&s)?);
    let names: Vec<String> = files
        .iter()
        .filter_map(|f| f.file_name().map(|n| n.to_string_lossy().into_owned()))
        .collect();
    eprintln!("wrote {}/: {}", a.out.display(), names.join(", "));
    Ok(())
}

fn simulate(a: SimulateArgs) -> Result<()> {
    let spec = stdio::load_network(&a.net)?;
    let dt = spec
        .resolve_dt(a.dt)
        .with_context(|| a.net.display().to_string())?;
    let net =
        sns::compile(&spec, dt).with_context(|| format!("{} at dt = {dt} s", a.net.display()))?;
    let inputs = match &a.input {
        Some(p) if stdio::is_dash(p) => Some(sns::io::read_inputs_from(
            std::io::stdin().lock(),
            p,
            net.input_names(),
        )?),
        Some(p) => Some(sns::io::read_inputs(p, net.input_names())?),
        None => None,
    };
    let steps = match (&inputs, a.steps) {
        (Some(t), Some(n)) if n > t.rows() => bail!(
            "--steps {n} asks for more steps than {} has rows ({})",
            a.input
                .as_ref()
                .map(|p| p.display().to_string())
                .unwrap_or_default(),
            t.rows()
        ),
        (Some(_), Some(n)) => n,
        (Some(t), None) => t.rows(),
        (None, Some(n)) => n,
        (None, None) => bail!("give --input IN.csv or --steps N"),
    };
    let var = match a.record {
        Record::Y => sns::Var::Y,
        Record::H => sns::Var::H,
        Record::A => sns::Var::A,
        Record::S => sns::Var::S,
    };
    if stdio::is_dash(&a.out) {
        let mut out = std::io::BufWriter::new(std::io::stdout().lock());
        sns::io::simulate_csv(&net, inputs.as_ref(), steps, var, &mut out)
            .and_then(|_| std::io::Write::flush(&mut out).map_err(sns::CsvError::Write))
            .map_err(|e| match e {
                sns::CsvError::Write(io) => anyhow::Error::new(stdio::Stdout(io)),
                other => other.into(),
            })?;
        return Ok(());
    }
    lab::simulate::simulate_to_csv(&net, inputs.as_ref(), steps, var, &a.out)?;
    eprintln!(
        "simulated {steps} steps of {} neurons -> {}",
        net.len(),
        a.out.display()
    );
    Ok(())
}
