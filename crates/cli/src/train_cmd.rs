//! `snsgrasp gradient` and `snsgrasp train`: parse, plan, run, report.

use std::path::PathBuf;

use crate::stdio::outln;
use anyhow::Result;
use clap::ValueEnum;
use indicatif::{ProgressBar, ProgressStyle};
use train::{FitParams, Keep, OptimizerKind};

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
    /// Adam (PyTorch's defaults: betas 0.9, 0.999, eps 1e-8).
    Adam,
    /// NAdam (PyTorch's defaults, momentum decay 4e-3).
    Nadam,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum KeepArg {
    /// The parameters after the last epoch.
    Last,
    /// The parameters of the epoch with the lowest validation loss (the earlier on a tie; needs --val).
    Best,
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
    /// Passes over the training data (each an update per mini-batch).
    #[arg(long)]
    epochs: usize,
    /// Sequences per mini-batch.
    #[arg(long)]
    batch: usize,
    /// Learning rate (of the first epoch).
    #[arg(long, allow_negative_numbers = true)]
    lr: f64,
    /// Optimiser.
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
    /// Which epoch's parameters network.toml gets.
    #[arg(long, value_enum, default_value = "last")]
    keep: KeepArg,
    /// Output folder: network.toml, history.csv, report.json, loss.png, loss.svg.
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
        keep: match a.keep {
            KeepArg::Last => Keep::Last,
            KeepArg::Best => Keep::Best,
        },
    };
    let plan = lab::fit::TrainPlan::new(&a.net, &a.data, a.val.as_deref(), &a.learn, params)?;
    let pb = ProgressBar::new(a.epochs as u64);
    pb.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:30}] epoch {pos}/{len} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let result = lab::fit::write_training(&plan, &a.out, |e| {
        pb.set_message(losses(e.loss, e.val_loss));
        pb.inc(1);
    });
    pb.finish_and_clear();
    let (report, _) = result?;
    eprintln!(
        "trained {} parameters for {} epochs: {} at the file's parameters (report.json) -> {} at epoch {} (history.csv, kept by --keep {})",
        report.params.len(),
        report.epochs,
        losses(report.initial_loss, report.initial_val_loss),
        losses(report.final_loss, report.final_val_loss),
        report.kept_epoch,
        report.keep,
    );
    eprintln!(
        "wrote {}/network.toml (epoch {}), history.csv, report.json, loss.png, loss.svg",
        a.out.display(),
        report.kept_epoch
    );
    Ok(())
}

/// `loss L[, val_loss V]`, four significant digits of the f64s the files hold.
fn losses(loss: f64, val: Option<f64>) -> String {
    let val = val
        .map(|v| format!(", val_loss {v:.3e}"))
        .unwrap_or_default();
    format!("loss {loss:.3e}{val}")
}
