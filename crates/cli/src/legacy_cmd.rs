//! `snsgrasp rig emulate --legacy`: the authors' gantry and grasper board
//! emulated on two pseudo-terminals in front of the Rapier scene, until
//! Ctrl-C (`docs/rig-protocol.md`, "The legacy link").

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::Ordering;
use std::time::Duration;

use super::rig_args::{stop_flag, SceneArgs};
use crate::stdio::outln;
use anyhow::{bail, Result};

#[derive(clap::Args, Debug)]
pub struct EmulateArgs {
    /// Emulate the authors' rig: a Marlin G-code gantry (115200 baud) and the Teensy grasper board (460800 baud), each on a pseudo-terminal whose path is printed.
    #[arg(long)]
    legacy: bool,
    #[command(flatten)]
    scene: SceneArgs,
    /// Object mass (g) until a host's reset gives another [default: the scene's].
    #[arg(long, allow_hyphen_values = true)]
    mass_g: Option<f64>,
    /// Seed of the sensor noise and offsets until a host's reset gives another.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Run this many times faster than real time, serial lines included (the host must give the same --time-scale).
    #[arg(long, default_value_t = 1.0)]
    time_scale: f64,
    /// A failure on demand, KIND@SECONDS after the first move (repeatable): gantry-silent, board-silent, gantry-garble, board-garble.
    #[arg(long = "fail", value_name = "KIND@SECONDS")]
    fail: Vec<String>,
    /// Folder for events.csv (what the emulators did), written when stopped.
    #[arg(long)]
    log: Option<PathBuf>,
}

/// Serves until Ctrl-C; prints the two paths and the `--rig` address.
pub fn emulate(a: &EmulateArgs) -> Result<ExitCode> {
    if !a.legacy {
        bail!("rig emulate: only the authors' rig is emulated: give --legacy");
    }
    let (scene, set) = a.scene.resolve()?;
    let mass_g = a.mass_g.unwrap_or(scene.default_mass_g());
    let mut p = rig::legacy::emulate::EmulatorParams::new(rig::VirtualParams {
        scene,
        scene_params: scene.with_set(&set, mass_g)?,
        mass_g,
        seed: a.seed,
        time_scale: a.time_scale,
        lockstep: false,
    });
    p.failures = a
        .fail
        .iter()
        .map(|f| rig::legacy::emulate::Failure::parse(f))
        .collect::<Result<_, _>>()?;
    let stop = stop_flag();
    let emu = rig::legacy::emulate::Emulator::start(p)?;
    outln!("gantry: {}", emu.gantry_path);
    outln!("grasper: {}", emu.grasper_path);
    outln!("--rig {}", emu.address());
    while !stop.load(Ordering::SeqCst) {
        std::thread::sleep(Duration::from_millis(50));
    }
    let events = emu.stop();
    if let Some(dir) = &a.log {
        std::fs::create_dir_all(dir)?;
        report::files::write_csv_atomic(&dir.join("events.csv"), &events)?;
        eprintln!("wrote {}/events.csv", dir.display());
    }
    Ok(ExitCode::SUCCESS)
}
