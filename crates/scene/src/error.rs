//! The one error type of the grasper's world, shared by this crate and
//! `grasper` (which re-exports it), and the rules it reports.
//!
//! Errors are raised only while validating inputs (scene parameters here,
//! grip-test and scripted-trial requests in `grasper`). Stepping a valid
//! scene never fails: non-finite commands are treated as "hold" and
//! out-of-range commands are clamped.

/// Everything that can be refused by this crate or `grasper`. Each variant
/// names the offending parameter and its value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GrasperError {
    /// A numeric parameter is non-finite or outside its allowed range.
    #[error("invalid {name} = {value}: {reason}")]
    InvalidParameter {
        /// Parameter name as spelled in the API (for example `object_mass_kg`).
        name: &'static str,
        /// The refused value.
        value: f64,
        /// What the value must satisfy.
        reason: &'static str,
    },
    /// A count parameter is outside its allowed range.
    #[error("invalid {name} = {value}: {reason}")]
    InvalidCount {
        /// Parameter name as spelled in the API.
        name: &'static str,
        /// The refused value.
        value: usize,
        /// What the value must satisfy.
        reason: &'static str,
    },
    /// A parameter set by its settable name (`SCENE_PARAMS`: the command
    /// line's `--scene-set`, a `[scene]` table, Python) is refused: the name
    /// and value as given, and the rule with its limit.
    #[error("invalid {name} = {value}: {rule}")]
    Setting {
        /// The settable name, as given (for example `box_x_m`).
        name: String,
        /// The refused value, as given.
        value: f64,
        /// What the value must satisfy, with its limit.
        rule: String,
    },
    /// A name that is not settable (`SCENE_PARAMS`).
    #[error("unknown scene parameter {name}; the scene parameters are {known}")]
    UnknownName {
        /// The name, as given.
        name: String,
        /// The settable names, comma-separated.
        known: String,
    },
    /// A scene config file that cannot be read or holds a bad item.
    #[error("scene config {}: {item}: {message}", path.display())]
    SceneFile {
        /// The file.
        path: std::path::PathBuf,
        /// The item: `file`, `TOML`, `base` or `[scene] NAME`.
        item: String,
        /// What is wrong, with the value.
        message: String,
    },
}

/// Refuses `value` for `name` unless it is finite and `ok(value)` holds.
pub fn check(
    name: &'static str,
    value: f64,
    ok: impl Fn(f64) -> bool,
    reason: &'static str,
) -> Result<(), GrasperError> {
    if value.is_finite() && ok(value) {
        Ok(())
    } else {
        Err(GrasperError::InvalidParameter {
            name,
            value,
            reason,
        })
    }
}

/// A rule one number must satisfy: its test and the reason an error gives
/// when the test fails. A non-finite value never passes.
#[derive(Debug, Clone, Copy)]
pub struct Rule {
    ok: fn(f64) -> bool,
    reason: &'static str,
}

impl Rule {
    /// Any finite value.
    pub const FINITE: Rule = Rule::new(|_| true, "must be finite");
    /// `>= 0`, a dimensionless coefficient.
    pub const NON_NEGATIVE: Rule = Rule::new(|v| v >= 0.0, "must be >= 0");
    /// `>= 0`, a length (m).
    pub const NON_NEGATIVE_M: Rule = Rule::new(|v| v >= 0.0, "must be >= 0 m");
    /// `> 0`, a dimensionless ratio.
    pub const POSITIVE: Rule = Rule::new(|v| v > 0.0, "must be > 0");
    /// `> 0`, a length (m).
    pub const POSITIVE_M: Rule = Rule::new(|v| v > 0.0, "must be > 0 m");
    /// `> 0`, a mass (kg).
    pub const POSITIVE_KG: Rule = Rule::new(|v| v > 0.0, "must be > 0 kg");
    /// `> 0`, a speed (m/s).
    pub const POSITIVE_M_S: Rule = Rule::new(|v| v > 0.0, "must be > 0 m/s");
    /// `> 0`, a force (N).
    pub const POSITIVE_N: Rule = Rule::new(|v| v > 0.0, "must be > 0 N");
    /// `> 0`, a frequency (Hz).
    pub const POSITIVE_HZ: Rule = Rule::new(|v| v > 0.0, "must be > 0 Hz");
    /// A pad pressure in (0, 10] psi, the range the soft-jaw law was fitted for.
    pub const PRESSURE_PSI: Rule = Rule::new(|v| v > 0.0 && v <= 10.0, "must be in (0, 10] psi");

    /// The rule `ok`, refused with `reason`.
    pub const fn new(ok: fn(f64) -> bool, reason: &'static str) -> Rule {
        Rule { ok, reason }
    }

    /// Refuses `value` for the parameter `name` unless it is finite and passes this rule.
    pub fn check(self, name: &'static str, value: f64) -> Result<(), GrasperError> {
        check(name, value, self.ok, self.reason)
    }
}
