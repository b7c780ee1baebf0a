//! What the rig commands share: the scene options and the Ctrl-C flag.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::Result;

/// A flag Ctrl-C sets, so a run can stop at its next tick and save what it has.
pub(crate) fn stop_flag() -> Arc<AtomicBool> {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    // A second handler cannot be installed; then Ctrl-C simply ends the process.
    let _ = ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst));
    stop
}

/// The scene options every rig command takes (`rig run`, `virtual`,
/// `experiment`, `emulate`), with one help text each.
#[derive(clap::Args, Debug)]
pub(crate) struct SceneArgs {
    /// The scene, sim or hardware: what a virtual rig or the emulators serve, and whose grasp and release points the network is given [default: the --scene-config file's base, else hardware].
    #[arg(long)]
    pub(crate) scene: Option<String>,
    /// A scene parameter, NAME=VALUE (repeatable; after --scene-config): gantry_accel_m_s2, muscle_tau_s, pad_psi_per_n, jaw_friction, ... (`snsgrasp params`).
    #[arg(
        long = "scene-set",
        value_name = "NAME=VALUE",
        allow_hyphen_values = true
    )]
    pub(crate) scene_set: Vec<String>,
    /// A scene config file: an optional base = "sim" | "hardware" and a [scene] table of NAME = VALUE (docs/scene.md; `rig calibrate` writes one).
    #[arg(long, value_name = "FILE")]
    pub(crate) scene_config: Option<std::path::PathBuf>,
}

impl SceneArgs {
    /// The base and the changed values (hardware unless told otherwise).
    pub(crate) fn resolve(
        &self,
    ) -> Result<(rig::RigScene, std::collections::BTreeMap<String, f64>)> {
        Ok(rig::rig_scene::scene_from_args(
            self.scene.as_deref(),
            self.scene_config.as_deref(),
            &self.scene_set,
            rig::RigScene::Hardware,
        )?)
    }
}
