//! `snsgrasp rig run|virtual|replay|experiment|calibrate`: parse, call the rig crate,
//! report. Ctrl-C sets a flag the loops watch (safe stop, logs flushed).

use std::io::{BufRead, Write};
use std::path::PathBuf;
use std::process::ExitCode;

use super::rig_args::{stop_flag, SceneArgs};
use crate::stdio::outln;
use anyhow::{bail, Context, Result};
use clap::Subcommand;

#[derive(Subcommand, Debug)]
pub enum Rig {
    /// Run one trial on a rig at 16.7 Hz; write ticks.csv, summary.json, run.toml.
    Run(RunArgs),
    /// Serve the simulated grasper over the rig protocol (a virtual rig) until Ctrl-C.
    Virtual(VirtualArgs),
    /// Feed a trial's logged states back through its controller; check the commands bit for bit.
    Replay {
        /// A folder written by `rig run`.
        dir: PathBuf,
        /// Not written by this binary (its build stays lean): given, the replay is refused, naming the Python command that writes the Rerun recording of the folder's ticks.csv (docs/python.md).
        #[arg(long, value_name = "FILE.rrd")]
        rerun: Option<PathBuf>,
    },
    /// The hardware rows of Table 1: conditions of k, blocked-random trials, table and plot.
    Experiment(ExperimentArgs),
    /// Fit scene parameters to logged rig runs by replaying their commands; write scene.toml, report.json, fit.png/.svg.
    Calibrate(CalibrateArgs),
    /// Emulate the authors' rig (--legacy: a Marlin gantry and the Teensy grasper board) on pseudo-terminals, serving the scene, until Ctrl-C.
    Emulate(super::legacy_cmd::EmulateArgs),
}

#[derive(clap::Args, Debug)]
pub struct CalibrateArgs {
    /// Folders written by `rig run` (or the trials/NNN_CONDITION folders of `rig experiment`).
    #[arg(required = true, value_name = "RUN_DIR")]
    runs: Vec<PathBuf>,
    /// Scene parameters to fit, comma-separated, e.g. jaw_friction,muscle_tau_s,pad_psi_per_n (docs/rig.md lists which can be fitted).
    #[arg(
        long,
        value_delimiter = ',',
        required = true,
        value_name = "NAME,NAME,..."
    )]
    fit: Vec<String>,
    /// The scene the fit starts from: hardware or sim.
    #[arg(long, default_value = "hardware")]
    scene: String,
    /// A scene config to start from instead (base = "hardware" and a [scene] table), e.g. an earlier calibration's scene.toml.
    #[arg(long, value_name = "FILE")]
    scene_config: Option<PathBuf>,
    /// Seed of the search (CMA-ES) and of the bootstrap of the intervals.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Most evaluations of the objective (each replays every run).
    #[arg(long, default_value_t = rig::calibrate::DEFAULT_BUDGET)]
    budget: usize,
    /// Output folder (new or empty): scene.toml, report.json, fit.png, fit.svg.
    #[arg(long)]
    out: PathBuf,
}

#[derive(clap::Args, Debug)]
pub struct RunArgs {
    /// udp:HOST:PORT, serial:PATH[@BAUD] or legacy:gantry=serial:PATH[@BAUD],grasper=serial:PATH[@BAUD][,NAME=VALUE...] (the authors' rig, docs/rig-protocol.md).
    #[arg(long)]
    rig: String,
    /// velocity, modulated or stiffness (the paper's hardware runs: modulated; stiffness commands the pad pressure).
    #[arg(long, default_value = "modulated")]
    controller: String,
    /// A controller or host parameter, NAME=VALUE (repeatable; after --config): k, tau_grasp, k_p, p_th_1, max_time_s, ...
    #[arg(long = "set", value_name = "NAME=VALUE", allow_hyphen_values = true)]
    set: Vec<String>,
    /// A config file whose [params] table sets controller parameters (e.g. the params.toml that `tune` writes); values equal to the lab's defaults are left at the rig's.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Network time step per tick: tick (default), SECONDS, or 1/240 (the authors' code).
    #[arg(long, default_value = "tick")]
    sns_dt: String,
    #[command(flatten)]
    scene: SceneArgs,
    /// Object mass for a virtual rig's reset (g) [default: the scene's].
    #[arg(long, allow_hyphen_values = true)]
    mass_g: Option<f64>,
    /// Seed of a virtual rig's reset.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Run this many times faster than real time (virtual rigs only; both sides must agree).
    #[arg(long, default_value_t = 1.0)]
    time_scale: f64,
    /// Inject faults on the host's link, e.g. drop=0.2,delay=0.1,delayed=0.1,corrupt=0.05,seed=1.
    #[arg(long)]
    faults: Option<String>,
    /// wall (the default; a real rig) or lockstep (a virtual rig started
    /// with --clock lockstep: host and rig advance tick by tick in rig time,
    /// so a seed gives the same trial at any speed or load; see docs/rig.md).
    #[arg(long, default_value = "wall")]
    clock: String,
    /// Pre-shared key file (at least 16 bytes): authenticate every frame with its HMAC; the rig must be given the same file (docs/rig-protocol.md).
    #[arg(long, value_name = "FILE")]
    key: Option<PathBuf>,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
}

#[derive(clap::Args, Debug)]
pub struct VirtualArgs {
    /// udp:HOST:PORT to listen on.
    #[arg(long)]
    listen: String,
    #[command(flatten)]
    scene: SceneArgs,
    /// Object mass (g) [default: the scene's].
    #[arg(long, allow_hyphen_values = true)]
    mass_g: Option<f64>,
    /// Seed of the sensor noise and offsets until a host's reset gives another.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Run this many times faster than real time (the host must use the same).
    #[arg(long, default_value_t = 1.0)]
    time_scale: f64,
    /// wall (the default: the scene advances with the wall clock) or
    /// lockstep (one tick of rig time per host command; the host must use
    /// --clock lockstep too; see docs/rig.md).
    #[arg(long, default_value = "wall")]
    clock: String,
    /// Pre-shared key file (at least 16 bytes): act only on frames authenticated with its HMAC; hosts must be given the same file (docs/rig-protocol.md).
    #[arg(long, value_name = "FILE")]
    key: Option<PathBuf>,
    /// Folder for events.csv and states.csv.
    #[arg(long)]
    log: PathBuf,
}

#[derive(clap::Args, Debug)]
pub struct ExperimentArgs {
    /// virtual, udp:HOST:PORT, serial:PATH[@BAUD] or legacy:gantry=serial:PATH,grasper=serial:PATH[,...] (the authors' rig).
    #[arg(long)]
    rig: String,
    /// Conditions, e.g. k=29,k=0.
    #[arg(long, default_value = "k=29,k=0")]
    conditions: String,
    /// Trials per condition.
    #[arg(long, default_value_t = 10)]
    trials: u32,
    /// Object mass (g).
    #[arg(long, default_value_t = 173.4, allow_hyphen_values = true)]
    mass_g: f64,
    /// Seed of the order and of the virtual rig.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    #[command(flatten)]
    scene: SceneArgs,
    /// A controller or host parameter, NAME=VALUE (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE", allow_hyphen_values = true)]
    set: Vec<String>,
    /// Network time step per tick: 1/240 (default: the authors' stepping,
    /// with which the paper's hardware parameters were tuned), tick, or SECONDS.
    #[arg(long, default_value = "1/240")]
    sns_dt: String,
    /// Run this many times faster than real time (virtual rigs only).
    #[arg(long, default_value_t = 1.0)]
    time_scale: f64,
    /// wall or lockstep [default: lockstep with --rig virtual, so a seed
    /// gives the same trials at any --time-scale and load; wall otherwise].
    #[arg(long)]
    clock: Option<String>,
    /// Output folder (an interrupted run's folder resumes; a finished one is refused).
    #[arg(long)]
    out: PathBuf,
}

/// `--clock`: `wall` or `lockstep`.
fn lockstep_of(clock: &str) -> Result<bool> {
    match clock {
        "wall" => Ok(false),
        "lockstep" => Ok(true),
        other => Err(rig::RigError::param("--clock", other, "expected wall or lockstep").into()),
    }
}

fn trial_of(
    controller: &str,
    scene: &SceneArgs,
    sets: &[String],
    sns_dt: &str,
    time_scale: f64,
    defaults: &[(&str, f64)],
) -> Result<rig::RigTrial> {
    let variant: pnp::Variant = controller.parse()?;
    if variant == pnp::Variant::Position {
        bail!("--controller position: the rig runs the velocity-control networks (velocity, modulated or stiffness)");
    }
    let (scene, scene_set) = scene.resolve()?;
    let mut t = rig::RigTrial::new(variant, scene);
    t.set_scene(scene_set)?;
    t.host.set("time_scale", time_scale)?;
    t.host.set("sns_dt_s", rig::runner::parse_sns_dt(sns_dt)?)?;
    for &(name, value) in defaults {
        t.host.set(name, value)?;
    }
    for s in sets {
        rig::runner::apply_set(&mut t, s)?;
    }
    Ok(t)
}

/// Runs a rig command; a trial that aborted exits 1.
pub fn run(cmd: &Rig) -> Result<ExitCode> {
    match cmd {
        Rig::Run(a) => {
            let address = rig::Address::parse(&a.rig)?;
            let mut sets = match &a.config {
                Some(file) => lab::experiment::params_settings(file)
                    .with_context(|| format!("--config {}", file.display()))?,
                None => Vec::new(),
            };
            sets.extend(a.set.iter().cloned());
            let mut t = trial_of(&a.controller, &a.scene, &sets, &a.sns_dt, a.time_scale, &[])?;
            if let Some(m) = a.mass_g {
                t.mass_g = m;
            }
            t.seed = a.seed;
            t.host.lockstep = lockstep_of(&a.clock)?;
            t.validate()?;
            let faults = a
                .faults
                .as_deref()
                .map(rig::FaultParams::parse)
                .transpose()?;
            let key = a.key.as_deref().map(rig::Key::read).transpose()?;
            let stop = stop_flag();
            let (s, stats) = rig::runner::run_at(&address, faults, key, &t, &stop, &a.out)?;
            outln!("{}", serde_json::to_string_pretty(&s)?);
            eprintln!(
                "wrote {}/: ticks.csv, summary.json, run.toml{}",
                a.out.display(),
                if stats.is_some() { ", faults.json" } else { "" }
            );
            if let Some(why) = &s.aborted {
                eprintln!("trial aborted: {why}");
                return Ok(ExitCode::from(1));
            }
            Ok(ExitCode::SUCCESS)
        }
        Rig::Virtual(a) => {
            let (scene, set) = a.scene.resolve()?;
            let mass_g = a.mass_g.unwrap_or(scene.default_mass_g());
            let scene_params = scene.with_set(&set, mass_g)?;
            let key = a.key.as_deref().map(rig::Key::read).transpose()?;
            let stop = stop_flag();
            let with: Vec<String> = set.iter().map(|(k, v)| format!("{k}={v}")).collect();
            eprintln!(
                "virtual {} rig{} listening on {}",
                scene.name(),
                if with.is_empty() {
                    String::new()
                } else {
                    format!(" ({})", with.join(" "))
                },
                a.listen
            );
            let c = rig::virtual_rig::serve_udp(
                &a.listen,
                rig::VirtualParams {
                    scene,
                    scene_params,
                    mass_g,
                    seed: a.seed,
                    time_scale: a.time_scale,
                    lockstep: lockstep_of(&a.clock)?,
                },
                key,
                &a.log,
                &stop,
            )?;
            eprintln!("stopped: {}", serde_json::to_string(&c)?);
            Ok(ExitCode::SUCCESS)
        }
        Rig::Replay { dir, rerun } => {
            if let Some(file) = rerun {
                return Err(rerun_refused(file, dir));
            }
            let r = rig::replay(dir)?;
            outln!(
                "replayed {} ticks ({} network steps): every command identical, bit for bit",
                r.ticks,
                r.network_ticks
            );
            Ok(ExitCode::SUCCESS)
        }
        Rig::Experiment(a) => experiment(a),
        Rig::Calibrate(a) => calibrate(a),
        Rig::Emulate(a) => super::legacy_cmd::emulate(a),
    }
}

/// Fits the scene to the runs: progress on stderr, the fitted table on stdout.
fn calibrate(a: &CalibrateArgs) -> Result<ExitCode> {
    use rig::calibrate::{calibrate, check_out, outputs, CalibrationSpec, Problem};
    check_out(&a.out)?;
    let spec = CalibrationSpec {
        runs: a.runs.clone(),
        fit: a.fit.iter().map(|s| s.trim().to_string()).collect(),
        scene: rig::RigScene::parse(&a.scene)?,
        scene_config: a.scene_config.clone(),
        seed: a.seed,
        budget: a.budget,
    };
    let p = Problem::load(&spec)?;
    eprintln!(
        "calibrating {} on {} runs (budget {} evaluations)",
        spec.fit.join(", "),
        p.runs.len(),
        spec.budget
    );
    let cal = calibrate(&p, &mut |xs| Ok(p.objectives(xs)), &mut |g| {
        let x: Vec<String> = g.best_x.iter().map(|v| format!("{v:.5}")).collect();
        eprintln!(
            "generation {:>3}  evaluations {:>4}  best {:.6}  at {}",
            g.generation,
            g.evaluations,
            g.best,
            x.join(", ")
        );
    })?;
    let files = outputs::write(&p, &cal, &a.out)?;
    outln!("| parameter | start | fitted | ci95 |");
    outln!("|---|---|---|---|");
    for f in &cal.parameters {
        outln!(
            "| {} | {} | {:.5} | [{:.5}, {:.5}]{} |",
            f.name,
            f.start,
            f.value,
            f.ci95[0],
            f.ci95[1],
            if f.identified {
                ""
            } else {
                " (not identified)"
            }
        );
    }
    let ch: Vec<String> = cal
        .residual_before
        .iter()
        .map(|(k, b)| {
            format!(
                "{k} {b:.3} -> {:.3}",
                cal.residual_after.get(k).copied().unwrap_or(f64::NAN)
            )
        })
        .collect();
    outln!("residual (RMS, scale units) {}", ch.join(", "));
    outln!(
        "objective {:.6} -> {:.6} in {} evaluations, {:.1} s",
        cal.objective_before,
        cal.objective_after,
        cal.evaluations,
        cal.seconds
    );
    let names: Vec<String> = files
        .iter()
        .filter_map(|f| f.file_name().map(|n| n.to_string_lossy().into_owned()))
        .collect();
    eprintln!("wrote {}/: {}", a.out.display(), names.join(", "));
    Ok(ExitCode::SUCCESS)
}

struct Terminal;

impl rig::experiment::Operator for Terminal {
    fn prepare(&mut self, n: usize, label: &str) -> Result<(), rig::RigError> {
        eprint!("trial {n} ({label}): place the object at its start, then press Enter ");
        let _ = std::io::stderr().flush();
        let mut line = String::new();
        let _ = std::io::stdin().lock().read_line(&mut line);
        Ok(())
    }
    fn outcome(&mut self, n: usize, label: &str) -> Option<bool> {
        eprint!(
            "trial {n} ({label}): was the object placed at the target? [y/n, Enter = unknown] "
        );
        let _ = std::io::stderr().flush();
        let mut line = String::new();
        std::io::stdin().lock().read_line(&mut line).ok()?;
        match line.trim() {
            "y" | "Y" | "yes" => Some(true),
            "n" | "N" | "no" => Some(false),
            _ => None,
        }
    }
}

/// The experiment the options describe, validated.
fn experiment_spec(a: &ExperimentArgs) -> Result<rig::experiment::ExperimentSpec> {
    use rig::experiment::{parse_conditions, ExperimentSpec, RigTarget};
    let target = RigTarget::parse(&a.rig)?;
    let conditions = parse_conditions(&a.conditions)?;
    // With the authors' stepping the network runs about 14x slower than real
    // time and one grasp attempt takes about 30 s of rig time: 240 s leaves
    // room for the repeated attempts that the modulation acts on.
    let defaults = [("max_time_s", rig::experiment::EXPERIMENT_MAX_TIME_S)];
    let mut t = trial_of(
        "modulated",
        &a.scene,
        &a.set,
        &a.sns_dt,
        a.time_scale,
        &defaults,
    )?;
    let default_clock = if target == RigTarget::Virtual {
        "lockstep"
    } else {
        "wall"
    };
    t.host.lockstep = lockstep_of(a.clock.as_deref().unwrap_or(default_clock))?;
    let spec = ExperimentSpec {
        rig: target,
        conditions,
        trials: a.trials,
        mass_g: a.mass_g,
        seed: a.seed,
        scene: t.scene,
        scene_set: t.scene_set,
        host: t.host,
        params: t.params,
    };
    spec.validate()?;
    Ok(spec)
}

/// Runs the rig experiment; exits 1 when it is interrupted or a trial
/// aborted, saying what was kept and how to go on.
fn experiment(a: &ExperimentArgs) -> Result<ExitCode> {
    let spec = experiment_spec(a)?;
    let stop = stop_flag();
    let r = rig::experiment::run(&spec, &a.out, &mut Terminal, &stop, &mut |row| {
        eprintln!(
            "trial {:>3} {:<8} success {:<5} attempts {} ticks {} rate {:.2} Hz misses {}{}",
            row.order,
            row.condition,
            row.success.map_or("?".into(), |v| v.to_string()),
            row.attempts,
            row.ticks,
            row.rate_hz,
            row.deadline_misses,
            row.aborted
                .as_deref()
                .map_or(String::new(), |a| format!(" aborted: {a}"))
        );
    })?;
    let table = std::fs::read_to_string(a.out.join("table_hw.md")).unwrap_or_default();
    outln!("{}", table.trim_end());
    outln!(
        "loop rate {:.3} Hz (mean over trials), deadline misses {} in {} ticks",
        r.mean_rate_hz,
        r.deadline_misses,
        r.ticks
    );
    eprintln!("wrote {}/: {}", a.out.display(), r.files.join(", "));
    Ok(completion_status(a, &r.completion))
}

/// Says what an unfinished or partly aborted run kept and how to go on:
/// exit 1 then, else success.
fn completion_status(a: &ExperimentArgs, c: &rig::experiment::Completion) -> ExitCode {
    if c.resumed > 0 {
        eprintln!("resumed after the {} trials journaled before", c.resumed);
    }
    if c.done < c.planned {
        eprintln!(
            "{}: {} of {} trials finished and kept in {}/trials.csv and trials/ (the trial \
             cut short is in interrupted/, not counted); table_hw.md is marked incomplete. \
             Run the same command again to resume with trial {}.",
            if c.interrupted {
                "interrupted"
            } else {
                "stopped"
            },
            c.done,
            c.planned,
            a.out.display(),
            c.done + 1
        );
        return ExitCode::from(1);
    }
    if !c.aborted.is_empty() {
        eprintln!(
            "{} of {} trials aborted (listed in table_hw.md); the results are incomplete",
            c.aborted.len(),
            c.planned
        );
        return ExitCode::from(1);
    }
    ExitCode::SUCCESS
}

/// The refusal of `--rerun`: the Rerun writer is the Python package's
/// (`snsgrasp.replay`, docs/python.md), so the default build needs no
/// Rerun SDK; the message names the command that writes `file` from `dir`.
pub(crate) fn rerun_refused(file: &std::path::Path, dir: &std::path::Path) -> anyhow::Error {
    anyhow::anyhow!(
        "--rerun = {}: this binary writes no Rerun recording; write one from the folder with \
         `python -m snsgrasp.replay {} --out {}` (pip install ./python rerun-sdk==0.47.0; docs/python.md)",
        file.display(),
        dir.display(),
        file.display()
    )
}
