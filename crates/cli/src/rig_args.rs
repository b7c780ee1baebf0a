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

/// The scene options of a rig command: `--scene`, `--scene-config`, `--scene-set`.
pub(crate) struct SceneArgs<'a> {
    pub(crate) scene: Option<&'a str>,
    pub(crate) config: Option<&'a std::path::Path>,
    pub(crate) sets: &'a [String],
}

impl SceneArgs<'_> {
    /// The base and the changed values (hardware unless told otherwise).
    pub(crate) fn resolve(
        &self,
    ) -> Result<(rig::RigScene, std::collections::BTreeMap<String, f64>)> {
        Ok(rig::rig_scene::scene_from_args(
            self.scene,
            self.config,
            self.sets,
            rig::RigScene::Hardware,
        )?)
    }
}
