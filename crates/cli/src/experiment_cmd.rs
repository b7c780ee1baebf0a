//! The `experiment` and `merge` subcommands: parse flags over an optional
//! config file into a `lab::experiment::ExperimentConfig`, show a progress
//! bar, print a short summary. All work is in `lab::experiment`.

use std::path::PathBuf;

use crate::stdio::outln;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use lab::experiment::{self, ExperimentOptions, ExperimentReport, RunOptions};

/// Flags of `snsgrasp experiment`; each overrides the config file.
#[derive(clap::Args, Debug)]
pub struct ExperimentArgs {
    /// TOML file: controllers, reps, objects, seed, noise, heavy_kg, light_kg, a [params] and a [scene] table (a list of values sweeps).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Comma-separated controllers, in output order [default: position,velocity,modulated].
    #[arg(long)]
    controllers: Option<String>,
    /// Repetitions; masses are drawn afresh for each [default: 3].
    #[arg(long)]
    reps: Option<u32>,
    /// Objects per group [default: 20].
    #[arg(long)]
    objects: Option<u32>,
    /// Seed of the masses and the sensor noise [default: 1].
    #[arg(long)]
    seed: Option<u64>,
    /// Std of the Gaussian noise on the sensed gripper position (m) [default: 0].
    #[arg(long, allow_hyphen_values = true)]
    noise: Option<f64>,
    /// Worker threads [default: all cores].
    #[arg(long)]
    threads: Option<usize>,
    /// NAME=VALUE sets a controller parameter; NAME=V1,V2,... sweeps it (repeatable).
    #[arg(
        long = "set",
        value_name = "NAME=V1,V2,...",
        allow_hyphen_values = true
    )]
    set: Vec<String>,
    /// NAME=VALUE sets a scene parameter; NAME=V1,V2,... sweeps it (repeatable); `snsgrasp params` lists every name with its range.
    #[arg(
        long = "scene-set",
        value_name = "NAME=V1,V2,...",
        allow_hyphen_values = true
    )]
    scene_set: Vec<String>,
    /// Units of Fig. 5's force panel: n (newtons) or norm (normalized, the paper's).
    #[arg(long, default_value = "norm")]
    force_units: String,
    /// Run only part I of N of the trials (1-based), e.g. 2/8.
    #[arg(long, value_name = "I/N")]
    shard: Option<String>,
    /// Output folder; an interrupted run resumes in it.
    #[arg(long)]
    out: PathBuf,
    /// Run this network file as controller VARIANT instead of the built one (repeatable).
    #[arg(long = "network", value_name = "VARIANT=FILE")]
    network: Vec<String>,
}

/// Flags of `snsgrasp merge`.
#[derive(clap::Args, Debug)]
pub struct MergeArgs {
    /// Output folders of the shards.
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// Output folder of the merged experiment.
    #[arg(long)]
    out: PathBuf,
    /// Units of Fig. 5's force panel: n (newtons) or norm (normalized).
    #[arg(long, default_value = "norm")]
    force_units: String,
}

impl ExperimentArgs {
    fn options(&self) -> ExperimentOptions {
        ExperimentOptions {
            config: self.config.clone(),
            controllers: self.controllers.clone(),
            reps: self.reps,
            objects: self.objects,
            seed: self.seed,
            noise: self.noise,
            threads: self.threads,
            set: self.set.clone(),
            scene_set: self.scene_set.clone(),
            shard: self.shard.clone(),
            network: self.network.clone(),
        }
    }
}

fn progress_bar(total: u64) -> ProgressBar {
    let pb = ProgressBar::new(total);
    let style = ProgressStyle::with_template(
        "{bar:30} {pos}/{len} trials, {msg}, {elapsed} elapsed, {eta} left",
    )
    .unwrap_or_else(|_| ProgressStyle::default_bar());
    pb.set_style(style);
    pb
}

fn print_report(r: &ExperimentReport, merged: bool) -> Result<()> {
    for l in &r.lines {
        let pct = if l.trials > 0 {
            100.0 * l.successes as f64 / l.trials as f64
        } else {
            f64::NAN
        };
        outln!(
            "{:<28} success {:>5.1} % ({}/{}), diverged {}",
            l.label,
            pct,
            l.successes,
            l.trials,
            l.diverged
        );
    }
    let rate = if r.wall_s > 0.0 {
        r.ran as f64 / r.wall_s
    } else {
        0.0
    };
    if merged {
        outln!("{} trials merged in {:.1} s", r.trials, r.wall_s);
    } else if r.ran == 0 {
        outln!(
            "{} trials, all resumed from the folder (none run now)",
            r.trials
        );
    } else {
        outln!(
            "{} trials ({} run now, {} resumed) in {:.1} s, {:.1} trials/s",
            r.trials,
            r.ran,
            r.resumed,
            r.wall_s,
            rate
        );
    }
    Ok(())
}

/// `snsgrasp experiment`.
pub fn run(a: &ExperimentArgs) -> Result<()> {
    let cfg = a.options().resolve()?;
    let units: experiment::ForceUnits = a.force_units.parse()?;
    for note in cfg.notes() {
        eprintln!("note: {note}");
    }
    let pb = progress_bar(0);
    let first = std::cell::Cell::new(true);
    let stop = stop_on_ctrl_c();
    let report = experiment::run(
        &cfg,
        &a.out,
        &RunOptions {
            threads: a.threads,
            force_units: units,
            stop: Some(stop.clone()),
            ..RunOptions::default()
        },
        &|p| {
            pb.set_length(p.total as u64);
            pb.set_position(p.done as u64);
            if first.replace(false) {
                pb.reset_eta();
            }
            let pct = if p.done > 0 {
                100.0 * p.successes as f64 / p.done as f64
            } else {
                0.0
            };
            pb.set_message(format!("success {pct:.1} %"));
        },
    )
    .with_context(|| format!("experiment into {}", a.out.display()));
    pb.finish_and_clear();
    let report = report?;
    if !report.finished {
        eprintln!(
            "interrupted: {} of {} trials are kept in {} (the journal of finished trials); \
             resume with the same command:\n  {}",
            report.ran + report.resumed,
            report.trials,
            a.out.join(experiment::JOURNAL).display(),
            resume_command()
        );
        std::process::exit(130);
    }
    print_report(&report, false)?;
    eprintln!(
        "wrote {}/trials.csv, summary.csv, table1.md, fig5.png, fig5.svg, fig6.png, fig6.svg,{} manifest.json",
        a.out.display(),
        if cfg.sweeps.is_empty() { "" } else { " sweep.png, sweep.svg," }
    );
    Ok(())
}

/// A flag that Ctrl-C sets (the run then stops after the trial that ends
/// next); a second Ctrl-C ends the process at once (exit code 130), the
/// journal keeping every trial finished before it.
pub(crate) fn stop_on_ctrl_c() -> Arc<AtomicBool> {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    let _ = ctrlc::set_handler(move || {
        if flag.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
    });
    stop
}

/// This process's command line, each argument quoted for a POSIX shell
/// where it needs it: what resumes an interrupted run.
pub(crate) fn resume_command() -> String {
    std::env::args()
        .map(|a| {
            let plain = !a.is_empty()
                && a.chars()
                    .all(|c| c.is_ascii_alphanumeric() || "-_./=,:+@%".contains(c));
            if plain {
                a
            } else {
                format!("'{}'", a.replace('\'', "'\\''"))
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// `snsgrasp merge`.
pub fn merge(a: &MergeArgs) -> Result<()> {
    let report = experiment::merge(&a.dirs, &a.out, a.force_units.parse()?)?;
    print_report(&report, true)?;
    eprintln!(
        "merged {} folders into {}/trials.csv, summary.csv, table1.md, fig5.png, fig5.svg, fig6.png, fig6.svg, manifest.json",
        a.dirs.len(),
        a.out.display()
    );
    Ok(())
}
