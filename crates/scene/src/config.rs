//! The scene config file: a named starting point and settable values by
//! name, as TOML (docs/scene.md, "A scene config file"):
//!
//! ```toml
//! base = "hardware"        # optional: "sim" (the default) or "hardware"
//!
//! [scene]
//! jaw_friction = 0.5
//! muscle_tau_s = 0.4
//! ```
//!
//! `rig virtual|run|experiment --scene-config FILE` read it, `rig
//! calibrate` writes it, and its `[scene]` table is the one an experiment
//! config file (`--config`) takes. Every value is checked as
//! `--scene-set` checks it; an error names the file, the item and the value.

use std::collections::BTreeMap;
use std::path::Path;

use crate::bases::SceneBase;
use crate::error::GrasperError;
use crate::named::SCENE_PARAMS;
use crate::params::SceneParams;

/// A scene as a base and the settable values that differ from it.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneConfig {
    /// `None`: the file names no base; the reader's default applies
    /// ([`SceneConfig::base_or`]).
    pub base: Option<SceneBase>,
    /// Settable names (`SCENE_PARAMS`) and their values, applied in name order.
    pub set: BTreeMap<String, f64>,
}

/// The file as TOML.
#[derive(Debug, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
struct SceneFile {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    base: Option<String>,
    #[serde(default)]
    scene: BTreeMap<String, toml::Value>,
}

impl SceneConfig {
    /// The config that changes nothing of `base`.
    pub fn of_base(base: SceneBase) -> SceneConfig {
        SceneConfig {
            base: Some(base),
            set: BTreeMap::new(),
        }
    }

    /// The config of `params` over `base`: every settable value of
    /// `params` that differs from the base's (other fields are the base's).
    pub fn from_params(base: SceneBase, params: &SceneParams) -> SceneConfig {
        let b = base.params();
        let set = SCENE_PARAMS
            .iter()
            .filter_map(|i| {
                let v = params.get_named(i.name)?;
                (b.get_named(i.name)?.to_bits() != v.to_bits()).then(|| (i.name.to_string(), v))
            })
            .collect();
        SceneConfig {
            base: Some(base),
            set,
        }
    }

    /// The file's base, else `default`.
    pub fn base_or(&self, default: SceneBase) -> SceneBase {
        self.base.unwrap_or(default)
    }

    /// Sets one value (as `--scene-set` does): checked at once against the
    /// base's scene with the values so far; `item` names where it was
    /// given in the error.
    pub fn set(&mut self, name: &str, value: f64, default: SceneBase) -> Result<(), GrasperError> {
        let mut p = self.params(default)?;
        apply(&mut p, name, value)?;
        self.set.insert(name.to_string(), value);
        Ok(())
    }

    /// The full scene: the base's (`default` if the file names none) with
    /// every value set, each validated as `--scene-set` validates it.
    pub fn params(&self, default: SceneBase) -> Result<SceneParams, GrasperError> {
        self.params_with_mass(default, self.base_or(default).default_mass_g())
    }

    /// [`SceneConfig::params`] with an object of `mass_g`.
    pub fn params_with_mass(
        &self,
        default: SceneBase,
        mass_g: f64,
    ) -> Result<SceneParams, GrasperError> {
        let mut p = self.base_or(default).params_with_mass(mass_g);
        for (name, &value) in &self.set {
            apply(&mut p, name, value)?;
        }
        p.validate()?;
        Ok(p)
    }

    /// Parses a scene config file's text; `path` names it in errors.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<SceneConfig, GrasperError> {
        let bad = |item: &str, message: String| GrasperError::SceneFile {
            path: path.to_path_buf(),
            item: item.to_string(),
            message,
        };
        let file: SceneFile = toml::from_str(text).map_err(|e| {
            bad(
                "TOML",
                e.to_string()
                    .trim_end()
                    .replace('\n', " ")
                    .replace("  ", " "),
            )
        })?;
        let base = match file.base.as_deref() {
            None => None,
            Some(b) => Some(
                SceneBase::parse(b)
                    .ok_or_else(|| bad("base", format!("{b:?} must be \"sim\" or \"hardware\"")))?,
            ),
        };
        let mut cfg = SceneConfig {
            base,
            set: BTreeMap::new(),
        };
        let default = cfg.base_or(SceneBase::Sim);
        for (name, value) in file.scene {
            let item = format!("[scene] {name}");
            let v = match value {
                toml::Value::Float(v) => v,
                toml::Value::Integer(i) => i as f64,
                other => return Err(bad(&item, format!("{other} is not a number"))),
            };
            cfg.set(&name, v, default)
                .map_err(|e| bad(&item, e.to_string()))?;
        }
        Ok(cfg)
    }

    /// Reads and checks a scene config file.
    pub fn read(path: &Path) -> Result<SceneConfig, GrasperError> {
        let text = std::fs::read_to_string(path).map_err(|e| GrasperError::SceneFile {
            path: path.to_path_buf(),
            item: "file".into(),
            message: e.to_string(),
        })?;
        SceneConfig::from_toml_str(&text, path)
    }

    /// The file's text: the base, then the `[scene]` table in name order.
    /// Numbers are written in their shortest exact form, so reading the
    /// text back gives the same values, bit for bit.
    pub fn to_toml(&self) -> String {
        let file = SceneFile {
            base: self.base.map(|b| b.name().to_string()),
            scene: self
                .set
                .iter()
                .map(|(k, &v)| (k.clone(), toml::Value::Float(v)))
                .collect(),
        };
        let body = toml::to_string(&file).unwrap_or_default();
        format!("# A scene: a base and settable values (docs/scene.md).\n{body}")
    }

    /// Writes the file through a temporary name and a rename, so a reader
    /// never sees it half written.
    pub fn write(&self, path: &Path) -> Result<(), GrasperError> {
        let err = |e: std::io::Error| GrasperError::SceneFile {
            path: path.to_path_buf(),
            item: "file".into(),
            message: e.to_string(),
        };
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let tmp = path.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
        std::fs::write(&tmp, self.to_toml()).map_err(err)?;
        std::fs::rename(&tmp, path).map_err(err)
    }
}

/// Sets `name` on `p`, refusing an unknown name with the list of known ones.
fn apply(p: &mut SceneParams, name: &str, value: f64) -> Result<(), GrasperError> {
    match p.set_named(name, value) {
        Some(r) => r,
        None => Err(GrasperError::UnknownName {
            name: name.to_string(),
            known: SCENE_PARAMS
                .iter()
                .map(|i| i.name)
                .collect::<Vec<_>>()
                .join(", "),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_written_scene_reads_back_the_same_scene_bit_for_bit() {
        let mut p = SceneBase::Hardware.params();
        for (name, v) in [
            ("jaw_friction", 0.4619),
            ("muscle_tau_s", 0.1 + 0.2),
            ("pad_psi_per_n", 1.0 / 30.0),
            ("gantry_accel_m_s2", 0.0),
        ] {
            p.set_named(name, v).unwrap().unwrap();
        }
        let cfg = SceneConfig::from_params(SceneBase::Hardware, &p);
        assert_eq!(cfg.set.len(), 4);
        let dir = std::env::temp_dir().join(format!("scene-config-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("scene.toml");
        cfg.write(&path).unwrap();
        let back = SceneConfig::read(&path).unwrap();
        assert_eq!(back, cfg);
        assert_eq!(back.params(SceneBase::Sim).unwrap(), p);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_bad_file_is_refused_naming_the_file_the_item_and_the_value() {
        let f = Path::new("s.toml");
        let e = |text: &str| SceneConfig::from_toml_str(text, f).unwrap_err().to_string();
        assert_eq!(
            e("[scene]\nmuscle_tau_s = -0.5\n"),
            "scene config s.toml: [scene] muscle_tau_s: invalid muscle_tau_s = -0.5: \
             must be in [0, 10] s (0 = no lag)"
        );
        assert_eq!(
            e("base = \"real\"\n"),
            "scene config s.toml: base: \"real\" must be \"sim\" or \"hardware\""
        );
        assert!(e("[scene]\ngravity = 1\n")
            .starts_with("scene config s.toml: [scene] gravity: unknown scene parameter gravity; the scene parameters are object_friction, "));
        assert_eq!(
            e("[scene]\njaw_friction = \"high\"\n"),
            "scene config s.toml: [scene] jaw_friction: \"high\" is not a number"
        );
        assert!(e("bse = 1\n").starts_with("scene config s.toml: TOML: "));
        // Integers are numbers; the base's values are the starting point.
        let c = SceneConfig::from_toml_str("base = \"hardware\"\n[scene]\nmuscle_tau_s = 1\n", f)
            .unwrap();
        let p = c.params(SceneBase::Sim).unwrap();
        assert_eq!((p.muscle_tau_s, p.jaw_max_force_n), (1.0, 2.5));
    }
}
