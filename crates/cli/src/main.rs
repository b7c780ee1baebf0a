//! `snsgrasp`: parse the command line, run the library, report, set the exit
//! code. Every error is printed once, as a chain, and exits with code 2.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand, ValueEnum};

#[derive(Parser, Debug)]
#[command(name = "snsgrasp", version, about = "Synthetic Nervous Systems with neuromodulation, and the soft grasper they control")]
struct Cli {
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

#[derive(ValueEnum, Clone, Copy, Debug)]
enum Record {
    Y,
    H,
    A,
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
        #[arg(long, default_value_t = 1000)]
        neurons: usize,
        /// Connection probability of each ordered pair, in [0, 1].
        #[arg(long, default_value_t = 0.1)]
        density: f64,
        #[arg(long, default_value_t = 1000)]
        steps: usize,
        /// Independent states stepped together.
        #[arg(long, default_value_t = 1)]
        batch: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Simulate(a) => simulate(a),
        Command::Demo {
            which: Demo::Modulation { out },
        } => {
            let s = lab::demo::write_modulation_demo(&out)?;
            let peaks: Vec<String> = s.pattern_peaks.iter().map(|p| format!("{p:.4}")).collect();
            println!("Fig. 2C peak response per pattern: {}", peaks.join(", "));
            for r in &s.enhancement {
                println!(
                    "Fig. 2E interval {:>5.1} s: enhancement {:>7.1} %",
                    r.interval_s, r.enhancement_pct
                );
            }
            println!("wrote {}/fig2.png, fig2.svg, fig2c_trace.csv, fig2e_enhancement.csv, fig2.json", out.display());
            Ok(())
        }
        Command::Bench {
            which:
                Bench::Sns {
                    neurons,
                    density,
                    steps,
                    batch,
                    seed,
                },
        } => {
            if neurons == 0 || steps == 0 || batch == 0 {
                bail!("--neurons, --steps and --batch must be at least 1 (got {neurons}, {steps}, {batch})");
            }
            if !(0.0..=1.0).contains(&density) {
                bail!("--density = {density} must be in [0, 1]");
            }
            let r = lab::bench::sns_step(neurons, density, steps, batch, seed);
            println!("{}", serde_json::to_string(&r)?);
            Ok(())
        }
    }
}

fn simulate(a: SimulateArgs) -> Result<()> {
    let spec = sns::NetworkSpec::load(&a.net)?;
    let dt = match (a.dt, spec.dt) {
        (Some(dt), _) | (None, Some(dt)) => dt,
        (None, None) => bail!(
            "{}: no time step: the file has no `dt` and --dt was not given",
            a.net.display()
        ),
    };
    let net = sns::compile(&spec, dt).with_context(|| format!("--dt {dt}"))?;
    let inputs = match &a.input {
        Some(p) => Some(sns::io::read_inputs(p, net.input_names())?),
        None => None,
    };
    let steps = match (&inputs, a.steps) {
        (Some(t), Some(n)) if n > t.rows() => bail!(
            "--steps {n} asks for more steps than {} has rows ({})",
            a.input.as_ref().map(|p| p.display().to_string()).unwrap_or_default(),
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
    };
    sns::io::simulate_to_csv(&net, inputs.as_ref(), steps, var, &a.out)?;
    eprintln!("simulated {steps} steps of {} neurons -> {}", net.len(), a.out.display());
    Ok(())
}
