//! The `learn` subcommand: trials one after another with the network's
//! learned values carried from each to the next (`docs/learning.md`).
//! All work is in `lab::learn`.

use std::path::PathBuf;

use anyhow::{Context, Result};
use lab::learn::{self, LearnOptions, LearnRunOptions};

use super::experiment_cmd::{progress_bar, resume_command, stop_on_ctrl_c};
use crate::stdio::outln;

/// Flags of `snsgrasp learn`.
#[derive(clap::Args, Debug)]
pub struct LearnArgs {
    /// position, velocity, modulated or plastic (a controller without plasticity is a fixed baseline).
    #[arg(long)]
    controller: String,
    /// Run this network file (e.g. an earlier run's learned.toml) instead of the built controller.
    #[arg(long)]
    network: Option<PathBuf>,
    /// An experiment config file: its [params] and [scene] tables, noise, light_kg and heavy_kg are used.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Override one controller parameter, NAME=VALUE (repeatable); see `snsgrasp params`.
    #[arg(long = "set", value_name = "NAME=VALUE", allow_hyphen_values = true)]
    set: Vec<String>,
    /// Set one scene parameter, NAME=VALUE (repeatable); see `snsgrasp params`.
    #[arg(
        long = "scene-set",
        value_name = "NAME=VALUE",
        allow_hyphen_values = true
    )]
    scene_set: Vec<String>,
    /// The boxes: blocks joined by +, each mix:P_H, light, heavy or list:M1,M2,... (kg), optionally *COUNT; e.g. light*100+heavy*100.
    #[arg(long, value_name = "SPEC")]
    sequence: String,
    /// Number of trials (must equal the sequence's count when every block has one).
    #[arg(long)]
    trials: Option<usize>,
    /// Seed of the masses and the sensor noise [default: 1].
    #[arg(long)]
    seed: Option<u64>,
    /// Output folder: curve.csv, learned.toml, curve.png, curve.svg, manifest.json; an interrupted run resumes in it.
    #[arg(long)]
    out: PathBuf,
}

/// `snsgrasp learn`.
pub fn run(a: &LearnArgs) -> Result<()> {
    let cfg = learn::LearnConfig::from_options(&LearnOptions {
        controller: a.controller.clone(),
        network: a.network.clone(),
        config: a.config.clone(),
        set: a.set.clone(),
        scene_set: a.scene_set.clone(),
        sequence: a.sequence.clone(),
        trials: a.trials,
        seed: a.seed,
    })?;
    let pb = progress_bar(cfg.trials as u64);
    let stop = stop_on_ctrl_c();
    let report = learn::run(
        &cfg,
        &a.out,
        &LearnRunOptions {
            stop: Some(stop),
            ..LearnRunOptions::default()
        },
        &|p| {
            pb.set_position(p.done as u64);
            let pct = if p.done > 0 {
                100.0 * p.successes as f64 / p.done as f64
            } else {
                0.0
            };
            let values = p.last.as_ref().map_or(String::new(), |r| {
                r.learned
                    .iter()
                    .map(|v| format!(" {v:.3}"))
                    .collect::<String>()
            });
            pb.set_message(format!("success {pct:.1} %{values}"));
        },
    )
    .with_context(|| format!("learn into {}", a.out.display()));
    pb.finish_and_clear();
    let report = report?;
    if !report.finished {
        eprintln!(
            "interrupted: {} of {} trials are kept in {}; resume with the same command:\n  {}",
            report.ran + report.resumed,
            report.trials,
            a.out.join(learn::JOURNAL).display(),
            resume_command()
        );
        std::process::exit(130);
    }
    outln!(
        "{} trials ({} run now, {} resumed) in {:.1} s, success {:.1} % ({}/{})",
        report.trials,
        report.ran,
        report.resumed,
        report.wall_s,
        100.0 * report.successes as f64 / report.trials as f64,
        report.successes,
        report.trials
    );
    for (name, value) in &report.learned {
        outln!("learned {name} = {value}");
    }
    eprintln!(
        "wrote {}/curve.csv, learned.toml, curve.png, curve.svg, manifest.json",
        a.out.display()
    );
    Ok(())
}
