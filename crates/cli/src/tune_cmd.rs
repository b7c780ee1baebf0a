//! `snsgrasp tune`: parse the flags into `lab::tune::TuneOptions`, show a
//! progress bar, print the best parameters. All work is in `lab::tune`.

use std::path::PathBuf;

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use lab::tune::{self, TuneOptions, TuneRunOptions};

use super::experiment_cmd::{resume_command, stop_on_ctrl_c};
use crate::stdio::outln;

/// Flags of `snsgrasp tune` (docs/tuning.md).
#[derive(clap::Args, Debug)]
pub struct TuneArgs {
    /// position, velocity or modulated.
    #[arg(long)]
    controller: String,
    /// Comma-separated controller parameters to fit (tunable: k, tau_m, delay, beta, tau_grasp, k_sns, force_threshold_n, contact_threshold_n).
    #[arg(long, value_name = "NAME,NAME,...")]
    fit: String,
    /// Search range of a fitted parameter, NAME=LO:HI, replacing its default (repeatable).
    #[arg(long = "range", value_name = "NAME=LO:HI", allow_hyphen_values = true)]
    range: Vec<String>,
    /// sim (lab trials at 240 Hz) or rig (the 16.7 Hz host loop with Eq 12 against a lockstep virtual rig) [default: rig with --scene hardware, else sim].
    #[arg(long)]
    path: Option<String>,
    /// sim or hardware: the scene (and, on the rig path, the virtual rig) [default: sim].
    #[arg(long)]
    scene: Option<String>,
    /// A scene config file: optional `base = "sim"|"hardware"` and a [scene] table of values (as `rig virtual --scene-config`).
    #[arg(long)]
    scene_config: Option<PathBuf>,
    /// NAME=VALUE sets a scene parameter after --scene-config (repeatable); `snsgrasp params` lists them.
    #[arg(
        long = "scene-set",
        value_name = "NAME=VALUE",
        allow_hyphen_values = true
    )]
    scene_set: Vec<String>,
    /// An experiment config file whose [params] table sets the starting controller parameters.
    #[arg(long)]
    config: Option<PathBuf>,
    /// NAME=VALUE sets a starting controller parameter (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE", allow_hyphen_values = true)]
    set: Vec<String>,
    /// Comma-separated box masses (g), cycled over an evaluation's trials [default: the scene's box].
    #[arg(long, value_name = "G,G,...")]
    masses_g: Option<String>,
    /// Trials per evaluation; trial i has the same seed and box for every candidate.
    #[arg(long, default_value_t = 10)]
    trials_per_eval: u32,
    /// Maximised: a preset (success; default = success-0.01*force-0.05*attempts; gentle = success-0.05*force-0.05*attempts) or terms [+-][COEF*]success|force|attempts.
    #[arg(long, default_value = "default", allow_hyphen_values = true)]
    objective: String,
    /// Seed of CMA-ES and of the trials.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Evaluations; whole generations of --popsize are run.
    #[arg(long)]
    budget: u32,
    /// Candidates per generation [default: 4 + floor(3 ln n), n fitted parameters].
    #[arg(long)]
    popsize: Option<u32>,
    /// CMA-ES's initial step, a fraction of each range.
    #[arg(long, default_value_t = 0.3)]
    sigma0: f64,
    /// Time limit of a trial (s) [default: 15 on the sim path, 240 s of rig time on the rig path].
    #[arg(long)]
    max_time: Option<f64>,
    /// Rig path: network time step per tick, 1/240 (the authors' stepping, as `rig experiment`), tick, or SECONDS [default: 1/240].
    #[arg(long)]
    sns_dt: Option<String>,
    /// Worker threads [default: all cores].
    #[arg(long)]
    threads: Option<usize>,
    /// Output folder; an interrupted run resumes in it.
    #[arg(long)]
    out: PathBuf,
}

impl TuneArgs {
    fn options(&self) -> TuneOptions {
        TuneOptions {
            controller: self.controller.clone(),
            fit: self.fit.clone(),
            ranges: self.range.clone(),
            path: self.path.clone(),
            scene: self.scene.clone(),
            scene_config: self.scene_config.clone(),
            scene_sets: self.scene_set.clone(),
            config: self.config.clone(),
            sets: self.set.clone(),
            masses_g: self.masses_g.clone(),
            trials_per_eval: self.trials_per_eval,
            objective: self.objective.clone(),
            seed: self.seed,
            budget: self.budget,
            popsize: self.popsize,
            sigma0: self.sigma0,
            max_time_s: self.max_time,
            sns_dt: self.sns_dt.clone(),
        }
    }
}

/// `snsgrasp tune`.
pub fn run(a: &TuneArgs) -> Result<()> {
    let spec = a.options().spec()?;
    let pb = ProgressBar::new(u64::from(spec.evaluations()));
    pb.set_style(
        ProgressStyle::with_template(
            "{bar:30} {pos}/{len} evaluations, {msg}, {elapsed} elapsed, {eta} left",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let stop = stop_on_ctrl_c();
    let report = tune::run(
        &spec,
        &a.out,
        &TuneRunOptions {
            threads: a.threads,
            stop: Some(stop),
            ..TuneRunOptions::default()
        },
        &|p| {
            pb.set_position(p.done as u64);
            if p.done > 0 {
                pb.set_message(format!("best objective {:.4}", p.best_objective));
            }
        },
    )
    .with_context(|| format!("tune into {}", a.out.display()));
    pb.finish_and_clear();
    let report = report?;
    if !report.finished {
        eprintln!(
            "interrupted: {} of {} evaluations are kept in {}; resume with the same command:\n  {}",
            report.evaluations,
            spec.evaluations(),
            a.out.join(tune::JOURNAL).display(),
            resume_command()
        );
        std::process::exit(130);
    }
    if let Some(b) = &report.best {
        let params: Vec<String> = b.params.iter().map(|(n, v)| format!("{n}={v}")).collect();
        outln!(
            "best {} (generation {}, candidate {}): objective {:.4}, success {:.1} %, mean max force {:.3} N, mean attempts {:.2}",
            params.join(" "),
            b.generation,
            b.index,
            b.result.objective,
            100.0 * b.result.success_rate,
            b.result.mean_max_force_n,
            b.result.mean_attempts
        );
    }
    outln!(
        "{} evaluations ({} run now, {} resumed), {} trials in {:.1} s, {:.2} trials/s",
        report.evaluations,
        report.ran,
        report.resumed,
        report.trials,
        report.wall_s,
        report.trials_per_s
    );
    eprintln!(
        "wrote {}/evals.csv, params.toml, report.json, convergence.png, convergence.svg",
        a.out.display()
    );
    Ok(())
}
