//! `snsgrasp gradient` and `snsgrasp train`: parse, plan, run, report.

use std::path::PathBuf;

use crate::stdio::outln;
use anyhow::Result;
use clap::ValueEnum;
use indicatif::{ProgressBar, ProgressStyle};
use train::{FitParams, OptimizerKind};

#[derive(clap::Args, Debug)]
pub struct GradientArgs {
    /// Network file (TOML, with `dt`).
    net: PathBuf,
    /// Data CSV: `sequence`, one column per input, `y:NEURON` targets.
    #[arg(long)]
    data: PathBuf,
    /// Parameter ids, comma-separated, `*` globs (e.g. `synapse.*->s*.w,neuron.s*.bias`).
    #[arg(long)]
    learn: String,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum Opt {
    Adam,
    Nadam,
}

#[derive(clap::Args, Debug)]
pub struct TrainArgs {
    /// Network file (TOML, with `dt`).
    net: PathBuf,
    /// Training data CSV.
    #[arg(long)]
    data: PathBuf,
    /// Validation data CSV (same targets).
    #[arg(long)]
    val: Option<PathBuf>,
    /// Parameter ids, comma-separated, `*` globs.
    #[arg(long)]
    learn: String,
    #[arg(long)]
    epochs: usize,
    /// Sequences per mini-batch.
    #[arg(long)]
    batch: usize,
    /// Learning rate.
    #[arg(long, allow_negative_numbers = true)]
    lr: f64,
    #[arg(long, value_enum, default_value = "adam")]
    optimizer: Opt,
    /// Learning rate multiplied by this after every epoch.
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    lr_decay: f64,
    /// Clip every gradient element to [-C, C].
    #[arg(long, allow_negative_numbers = true)]
    clip_grad: Option<f64>,
    /// Seed of the shuffling.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
}

pub fn gradient(a: &GradientArgs) -> Result<()> {
    let plan = lab::fit::TrainPlan::new(&a.net, &a.data, None, &a.learn, FitParams::default())?;
    outln!("{}", plan.gradient_json()?);
    Ok(())
}

pub fn train(a: &TrainArgs) -> Result<()> {
    let params = FitParams {
        epochs: a.epochs,
        batch: a.batch,
        lr: a.lr,
        optimizer: match a.optimizer {
            Opt::Adam => OptimizerKind::Adam,
            Opt::Nadam => OptimizerKind::NAdam,
        },
        lr_decay: a.lr_decay,
        clip_grad: a.clip_grad,
        seed: a.seed,
    };
    let plan = lab::fit::TrainPlan::new(&a.net, &a.data, a.val.as_deref(), &a.learn, params)?;
    let pb = ProgressBar::new(a.epochs as u64);
    pb.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:30}] epoch {pos}/{len} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let result = lab::fit::write_training(&plan, &a.out, |e| {
        let val = e
            .val_loss
            .map(|v| format!(", val {v:.4e}"))
            .unwrap_or_default();
        pb.set_message(format!("loss {:.4e}{val}", e.loss));
        pb.inc(1);
    });
    pb.finish_and_clear();
    let (report, _) = result?;
    eprintln!(
        "trained {} parameters: loss {:.4e} -> {:.4e}; wrote {}/network.toml, history.csv, report.json, loss.png, loss.svg",
        report.params.len(),
        report.initial_loss,
        report.final_loss,
        a.out.display()
    );
    Ok(())
}
