//! `snsgrasp layer2 ...`: the authors' training of sensory layer 2 (data,
//! untrained network, installing a trained layer, the report tables).

use std::path::{Path, PathBuf};

use crate::stdio::outln;
use anyhow::{Context, Result};
use clap::Subcommand;
use lab::layer2;

#[derive(Subcommand, Debug)]
pub enum Layer2 {
    /// Write the authors' synthetic training data for sensory layer 2.
    Data {
        /// Sequences to draw (each with constant inputs).
        #[arg(long, default_value_t = 10_000)]
        sequences: usize,
        /// Rows (steps) per sequence; the inputs are constant.
        #[arg(long, default_value_t = 240)]
        steps: usize,
        /// Seed of the draws (another seed gives held-out data).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// `step`: the authors' labels (1 above the threshold); `ramp`: the
        /// hand-set layer's output clip(steepness (x - theta), 0, 1), what the
        /// controller's later layers expect.
        #[arg(long, default_value = "ramp")]
        labels: layer2::Labels,
        /// Output data CSV in the training format (`sequence`, the 12 inputs, a `y:` target per layer-2 neuron).
        #[arg(long)]
        out: PathBuf,
    },
    /// Write the modulated controller network with an untrained layer 2 (authors' init).
    Untrained {
        /// Output network file (TOML).
        #[arg(long)]
        out: PathBuf,
    },
    /// Put a trained layer 2 into the built modulated controller; print the report tables.
    Install {
        /// The trained network (from `snsgrasp train`).
        #[arg(long)]
        trained: PathBuf,
        /// Held-out data (from `layer2 data` with another seed) for the error table.
        #[arg(long)]
        heldout: Option<PathBuf>,
        /// Output network file (TOML): the controller with the trained layer 2.
        #[arg(long)]
        out: PathBuf,
    },
}

pub fn run(cmd: &Layer2) -> Result<()> {
    let p = pnp::ControllerParams::default();
    let dt = grasper::SceneParams::default().dt_s;
    match cmd {
        Layer2::Data {
            sequences,
            steps,
            seed,
            labels,
            out,
        } => {
            layer2::write_data_labelled(out, *sequences, *steps, *seed, &p, *labels)?;
            eprintln!(
                "wrote {} ({sequences} sequences x {steps} steps)",
                out.display()
            );
        }
        Layer2::Untrained { out } => {
            let spec = layer2::untrained(&p, dt);
            crate::stdio::write_file(out, spec.to_toml_string()?.as_bytes())?;
            eprintln!(
                "wrote {}; train it with --learn '{}'",
                out.display(),
                layer2::LEARN
            );
        }
        Layer2::Install {
            trained,
            heldout,
            out,
        } => install(trained, heldout.as_deref(), out, &p, dt)?,
    }
    Ok(())
}

/// `snsgrasp layer2 install`: the trained layer 2 put into the modulated
/// controller, with its thresholds against the hand-set ones.
fn install(
    trained: &Path,
    heldout: Option<&Path>,
    out: &Path,
    p: &pnp::ControllerParams,
    dt: f64,
) -> Result<()> {
    let t = sns::NetworkSpec::load(trained)?;
    let mut hand = pnp::build(pnp::Variant::Modulated, p);
    hand.dt = Some(dt);
    let spec = layer2::install(&t, hand.clone());
    pnp::check_network(&spec).with_context(|| format!("{}", trained.display()))?;
    sns::compile(&spec, dt).with_context(|| format!("{}", trained.display()))?;
    let errors = match heldout {
        Some(h) => {
            let model =
                train::Model::new(&t, dt).with_context(|| format!("{}", trained.display()))?;
            let data = train::Dataset::load(h, &model)?;
            Some(layer2::label_errors(&t, dt, &data)?)
        }
        None => None,
    };
    crate::stdio::write_file(out, spec.to_toml_string()?.as_bytes())?;
    outln!("| neuron | source | unit | ramp start: hand-set theta | trained | vs theta % | 1/2 crossing: hand-set | trained | vs hand-set % |");
    outln!("|---|---|---|---|---|---|---|---|---|");
    for r in layer2::thresholds(&hand, &t, p) {
        outln!(
            "| {} | {} | {} | {:.4} | {:.4} | {:+.1} | {:.4} | {:.4} | {:+.1} |",
            r.neuron,
            r.source,
            r.unit,
            r.theta,
            r.trained_start,
            r.start_error_pct,
            r.hand,
            r.trained,
            r.error_vs_crossing_pct
        );
    }
    if let Some(errors) = errors {
        outln!();
        outln!("| neuron | held-out misclassified % | mean abs error |");
        outln!("|---|---|---|");
        for e in errors {
            outln!(
                "| {} | {:.2} | {:.4} |",
                e.neuron,
                e.misclassified_pct,
                e.mean_abs_error
            );
        }
    }
    eprintln!("wrote {}", out.display());
    Ok(())
}
